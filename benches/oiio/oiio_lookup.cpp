// OpenImageIO's TextureSystem on the filter study's own lookups, so that the
// two are timed in one run on one machine (`benches/src/oiio.rs` compiles
// and drives this program where OpenImageIO is installed).
//
//   oiio_lookup make RAW WIDTH HEIGHT OUT.tx
//       RAW: WIDTH x HEIGHT premultiplied RGBA8, rows top down. Writes a
//       tiled, mip-mapped texture as maketx would (64 x 64 tiles, box
//       filtered levels, 8 bits per channel).
//   oiio_lookup time TEXTURE MODE SWRAP TWRAP LOOKUPS RESULTS
//       LOOKUPS: float32 records (s, t, dsdx, dtdx, dsdy, dtdy), in batches
//       of 256 (the last may be short). MODE: closest | bilinear | trilinear
//       | aniso | aniso-bicubic. SWRAP, TWRAP: black | clamp | periodic.
//       Writes float32 RGBA per lookup to RESULTS and prints
//       "ns_per_lookup X": the median of 9 runs of at least 30 ms over all
//       lookups, after one pass that warms the cache (one thread).
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/texture.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

using namespace OIIO;

static int fail(const std::string &message) {
    std::fprintf(stderr, "oiio_lookup: %s\n", message.c_str());
    return 1;
}

static bool read_file(const char *path, std::vector<char> &bytes) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    return true;
}

static int make(const char *raw, int width, int height, const char *out) {
    std::vector<char> bytes;
    if (!read_file(raw, bytes)) return fail(std::string("cannot read ") + raw);
    if (bytes.size() != size_t(width) * size_t(height) * 4) return fail("RAW is not WIDTH x HEIGHT x 4 bytes");
    ImageSpec spec(width, height, 4, TypeDesc::UINT8);
    spec.alpha_channel = 3;
    ImageBuf src(spec, bytes.data());
    ImageSpec config;
    config.tile_width = 64;
    config.tile_height = 64;
    config.attribute("maketx:filtername", "box");
    config.attribute("compression", "none");
    if (!ImageBufAlgo::make_texture(ImageBufAlgo::MakeTxTexture, src, out, config))
        return fail("make_texture: " + OIIO::geterror());
    return 0;
}

static bool wrap_of(const char *name, TextureOpt::Wrap &wrap) {
    if (std::strcmp(name, "black") == 0) wrap = TextureOpt::WrapBlack;
    else if (std::strcmp(name, "clamp") == 0) wrap = TextureOpt::WrapClamp;
    else if (std::strcmp(name, "periodic") == 0) wrap = TextureOpt::WrapPeriodic;
    else return false;
    return true;
}

static bool mode_of(const char *name, TextureOpt &opt) {
    if (std::strcmp(name, "closest") == 0) {
        opt.interpmode = TextureOpt::InterpClosest;
        opt.mipmode = TextureOpt::MipModeOneLevel;
    } else if (std::strcmp(name, "bilinear") == 0) {
        opt.interpmode = TextureOpt::InterpBilinear;
        opt.mipmode = TextureOpt::MipModeOneLevel;
    } else if (std::strcmp(name, "trilinear") == 0) {
        opt.interpmode = TextureOpt::InterpBilinear;
        opt.mipmode = TextureOpt::MipModeTrilinear;
    } else if (std::strcmp(name, "aniso") == 0) {
        opt.interpmode = TextureOpt::InterpBilinear;
        opt.mipmode = TextureOpt::MipModeAniso;
    } else if (std::strcmp(name, "aniso-bicubic") == 0) {
        // OpenImageIO's defaults.
        opt.interpmode = TextureOpt::InterpSmartBicubic;
        opt.mipmode = TextureOpt::MipModeAniso;
    } else {
        return false;
    }
    return true;
}

static int time_lookups(char **argv) {
    const char *texture = argv[0];
    TextureOpt opt;
    if (!mode_of(argv[1], opt)) return fail(std::string("unknown mode ") + argv[1]);
    if (!wrap_of(argv[2], opt.swrap) || !wrap_of(argv[3], opt.twrap)) return fail("unknown wrap");
    opt.anisotropic = 32;
    std::vector<char> bytes;
    if (!read_file(argv[4], bytes)) return fail(std::string("cannot read ") + argv[4]);
    size_t n = bytes.size() / (6 * sizeof(float));
    std::vector<float> in(n * 6);
    std::memcpy(in.data(), bytes.data(), n * 6 * sizeof(float));
    std::vector<float> out(n * 4);

    TextureSystem *ts = TextureSystem::create(false);
    ts->attribute("max_memory_MB", 4096.0f);
    ts->attribute("max_open_files", 100);
    TextureSystem::TextureHandle *handle = ts->get_texture_handle(ustring(texture));
    TextureSystem::Perthread *thread = ts->get_perthread_info();
    if (!handle) return fail("no handle: " + ts->geterror());

    bool ok = true;
    auto pass = [&]() {
        for (size_t i = 0; i < n; i++) {
            const float *l = &in[6 * i];
            ok &= ts->texture(handle, thread, opt, l[0], l[1], l[2], l[3], l[4], l[5], 4, &out[4 * i]);
        }
    };
    pass();
    if (!ok) return fail("texture: " + ts->geterror());
    std::vector<double> runs;
    for (int r = 0; r < 9; r++) {
        auto start = std::chrono::steady_clock::now();
        size_t passes = 0;
        double elapsed = 0;
        do {
            pass();
            passes++;
            elapsed = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
        } while (elapsed < 30e6);
        runs.push_back(elapsed / double(passes * n));
    }
    std::sort(runs.begin(), runs.end());
    std::ofstream results(argv[5], std::ios::binary);
    results.write(reinterpret_cast<const char *>(out.data()), std::streamsize(out.size() * sizeof(float)));
    if (!results) return fail(std::string("cannot write ") + argv[5]);
    std::printf("ns_per_lookup %.3f\n", runs[runs.size() / 2]);
    TextureSystem::destroy(ts);
    return 0;
}

int main(int argc, char **argv) {
    if (argc == 6 && std::strcmp(argv[1], "make") == 0)
        return make(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), argv[5]);
    if (argc == 8 && std::strcmp(argv[1], "time") == 0) return time_lookups(argv + 2);
    std::fprintf(stderr,
                 "usage: oiio_lookup make RAW WIDTH HEIGHT OUT.tx\n"
                 "       oiio_lookup time TEXTURE MODE SWRAP TWRAP LOOKUPS RESULTS\n");
    return 2;
}
