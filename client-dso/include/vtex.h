/*
 * vtex.h — the C interface of the vtex client library (libvtex_client.so).
 *
 * A renderer's shader plug-in connects once to the vtex daemon, binds a
 * texture per shading grid (the "uniform" call), and looks up a whole grid of
 * micropolygons per call. Each lookup is a quad in texture space (u to the
 * right, v downward, [0,1]^2 over the texture; outside it the texture's wrap
 * modes apply) and a filter name; the answer is one RGBA value per quad.
 *
 * Results: four floats R G B A per lookup, each finite and in [0,1], with
 * alpha PREMULTIPLIED (no colour channel exceeds alpha). Colour is LINEAR
 * light by default: texels (sRGB-encoded in the tiles) are decoded before
 * filtering, so averages are averages of light; vtex_lookup_options.output
 * = VTEX_OUTPUT_ENCODED returns sRGB-encoded colour instead (still
 * premultiplied: the encoded value of the unpremultiplied colour, times
 * alpha). A lookup whose input has a NaN or an infinity returns (0,0,0,0).
 *
 * Errors: every function that can fail returns a vtex_status; VTEX_OK (0) is
 * success. After a failure, vtex_last_error() describes it, for the calling
 * thread. No function panics, aborts or blocks past the connection's deadline.
 *
 * Threads: a vtex_client and its textures may be used from any number of
 * threads at once, except vtex_close, which must not run concurrently with
 * any other call on the same client.
 *
 * CPU: any x86-64 (the library is built for SSE2). Where the CPU has AVX2
 * (x86-64-v3), the lookup loops run a second build of the same code for it,
 * chosen once at run time; the values are the same bit for bit.
 *
 * Fork: a client is bound to the process that connected it. In a forked
 * child, every call on an inherited client fails with VTEX_ERR_FORKED (fast,
 * without touching the parent's connection); vtex_close on it in the child
 * releases nothing of the parent's. A child that wants textures opens its
 * own client with vtex_connect.
 *
 * Structs (vtex_options, vtex_texture_info, vtex_stats) are plain data,
 * owned by the caller; the library keeps no pointer to them.
 *
 * Pointers: "borrowed" arguments are only read (or written) during the call
 * and never kept. Passing a pointer the documentation says must not be NULL
 * as NULL returns VTEX_ERR_NULL; dangling or too-short arrays are undefined
 * behaviour, as everywhere in C.
 */
#ifndef VTEX_H
#define VTEX_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The version of this interface; vtex_abi_version() returns the library's. */
#define VTEX_ABI_VERSION 2u /* 2: linear-light results, lookup options */

/* Status codes. */
typedef int32_t vtex_status;
enum {
    VTEX_OK = 0,
    VTEX_ERR_NULL = 1,           /* a pointer that must not be NULL was NULL */
    VTEX_ERR_INVALID = 2,        /* malformed argument: not UTF-8, bad options, a
                                    texture of another client, bad wrap code */
    VTEX_ERR_UNKNOWN_FILTER = 3, /* filter name not known (never a silent default) */
    VTEX_ERR_CONNECT = 4,        /* the daemon cannot be reached */
    VTEX_ERR_DEADLINE = 5,       /* the daemon did not answer within the deadline */
    VTEX_ERR_SERVER = 6,         /* the daemon refused (e.g. no such texture) */
    VTEX_ERR_FORKED = 7,         /* the client belongs to the parent process */
    VTEX_ERR_PROTOCOL = 8,       /* the daemon's answer breaks the contract */
    VTEX_ERR_INTERNAL = 9        /* a bug in this library, caught at the boundary */
};

/* Wrap modes for vtex_bind. */
enum {
    VTEX_WRAP_DEFAULT = 0,  /* the texture's own mode */
    VTEX_WRAP_PERIODIC = 1, /* repeat */
    VTEX_WRAP_CLAMP = 2,    /* repeat the edge texel */
    VTEX_WRAP_BLACK = 3     /* transparent black beyond the edge */
};

/* A connection: opaque; created by vtex_connect, freed by vtex_close. */
typedef struct vtex_client vtex_client;

/* A bound texture: opaque; owned by its client, valid until vtex_close of
 * that client. Never free it. */
typedef struct vtex_texture vtex_texture;

/* Connection options. Initialise with vtex_options_default, then change
 * fields; zero in a field means "the default". */
typedef struct vtex_options {
    uint32_t struct_size;  /* sizeof(vtex_options): set by vtex_options_default */
    uint32_t deadline_ms;  /* limit on connecting and on every request; default 5000 */
    uint64_t cache_bytes;  /* budget of the in-process tile cache, shared by all
                              threads of the client; default 256 MiB. Tiles in
                              use by running lookups may exceed it briefly. */
    double max_anisotropy; /* default cap on a footprint's major/minor ratio
                              (values below 1 or not finite: 32; above 64:
                              64) */
} vtex_options;

/* What a lookup returns (vtex_lookup_options.output). */
enum {
    VTEX_OUTPUT_LINEAR = 0, /* linear-light colour, premultiplied (default) */
    VTEX_OUTPUT_ENCODED = 1 /* sRGB-encoded colour, premultiplied */
};

/* Options of one lookup call. Initialise with vtex_lookup_options_default,
 * then change fields. Plain data, owned by the caller, only read during the
 * call. */
typedef struct vtex_lookup_options {
    uint32_t struct_size;  /* sizeof(vtex_lookup_options): set by the default */
    int32_t output;        /* VTEX_OUTPUT_*; default VTEX_OUTPUT_LINEAR */
    double width;          /* multiplies each quad about its centre: > 1 blurs,
                              < 1 sharpens, 0 is a point; finite and >= 0;
                              default 1 */
    double max_anisotropy; /* cap on the major/minor ratio for "box" and
                              "gaussian" (beyond it the minor axis is widened:
                              blur, never more work); 0 or below 1: the
                              client's (vtex_options.max_anisotropy); at most
                              64 (larger values are taken as 64) */
} vtex_lookup_options;

/* A bound texture's description. */
typedef struct vtex_texture_info {
    uint64_t texture_id;    /* content-derived id */
    double width, height;   /* canvas size in SVG user units */
    uint32_t tile_size;     /* texels per tile side, gutter excluded */
    uint32_t gutter;
    uint32_t max_level;     /* deepest level: tile_size * 2^max_level texels
                               on the longer side */
    int32_t wrap_u, wrap_v; /* VTEX_WRAP_* in effect */
} vtex_texture_info;

/* Counters of one client (monotonic except the cache_resident_* gauges). */
typedef struct vtex_stats {
    uint64_t open_calls;      /* Open requests (first bind of a name) */
    uint64_t get_tiles_calls; /* GetTiles requests: at most one per lookup call
                                 (two after a daemon restart, see vtex_lookup_quads) */
    uint64_t tiles_fetched;
    uint64_t batches;         /* lookup calls */
    uint64_t lookups;         /* quads looked up */
    uint64_t nonfinite_lookups; /* quads with a NaN/Inf coordinate */
    uint64_t cache_hits, cache_misses, cache_evictions; /* per tile per batch */
    uint64_t cache_resident_tiles, cache_resident_bytes, cache_budget_bytes;
} vtex_stats;

/* The library's VTEX_ABI_VERSION. Thread-safe; cannot fail. */
uint32_t vtex_abi_version(void);

/* Fills *out with the default options.
 * out: borrowed, must not be NULL. Thread-safe. */
vtex_status vtex_options_default(vtex_options *out);

/* Connects to the daemon, waiting at most the deadline.
 * endpoint: borrowed, may be NULL. "http://host:port" or "host:port"; NULL
 *           or "" means the VTEX_SERVER environment variable, else
 *           "http://127.0.0.1:7878".
 * options:  borrowed, may be NULL (all defaults); struct_size must match.
 * out:      must not be NULL; on VTEX_OK receives a new client, which the
 *           caller owns and frees with vtex_close. Untouched on failure.
 * Starts the client's own threads (one I/O thread). Thread-safe.
 * Errors: VTEX_ERR_CONNECT (nobody listening), VTEX_ERR_DEADLINE, VTEX_ERR_INVALID. */
vtex_status vtex_connect(const char *endpoint, const vtex_options *options, vtex_client **out);

/* Closes a client: joins its threads and frees its tiles and textures (every
 * vtex_texture of it becomes invalid). Call it before unloading the library.
 * client: owned; consumed; may be NULL (no-op). No other call on this client
 *         may be running or follow. In a forked child it frees nothing of the
 *         parent's connection (the memory is left as it is). */
vtex_status vtex_close(vtex_client *client);

/* Changes the deadline of later requests of this client (milliseconds, > 0).
 * client: borrowed, must not be NULL. Thread-safe. */
vtex_status vtex_set_deadline_ms(vtex_client *client, uint32_t deadline_ms);

/* Binds a texture by name: the per-grid uniform call. The first bind of a
 * (name, wrap_u, wrap_v) asks the daemon (one round trip); later binds of it
 * are a table look-up and return the same pointer. A restarted daemon is
 * told about the texture again transparently; if its file has changed (a new
 * content id), the lookup fails with VTEX_ERR_SERVER and the next vtex_bind
 * of the name returns the new texture (the old pointer stays valid and keeps
 * its old tiles).
 * client: borrowed, must not be NULL.
 * name:   borrowed, must not be NULL; UTF-8 path relative to the daemon's
 *         texture root, e.g. "world-110m.svgz".
 * wrap_u, wrap_v: VTEX_WRAP_*.
 * out:    must not be NULL; on VTEX_OK receives a texture owned by the client
 *         (valid until vtex_close of the client; do not free).
 * Thread-safe. Errors: VTEX_ERR_SERVER (no such texture), VTEX_ERR_DEADLINE, ... */
vtex_status vtex_bind(vtex_client *client, const char *name, int32_t wrap_u, int32_t wrap_v,
                      const vtex_texture **out);

/* Describes a bound texture.
 * texture: borrowed, must not be NULL. out: must not be NULL. Thread-safe. */
vtex_status vtex_texture_describe(const vtex_texture *texture, vtex_texture_info *out);

/* Looks up a batch (e.g. one shading grid): n quads, n RGBA results.
 * A batch costs at most ONE request to the daemon, for the tiles the
 * in-process cache lacks; none when it holds them all. One exception: a
 * daemon restarted since the bind no longer knows the texture, and the batch
 * then opens it again and repeats its request once (each within the deadline).
 * A batch whose quads need more than 65,536 distinct tiles it lacks fails with
 * VTEX_ERR_SERVER (the daemon's limit per request): split such batches.
 * A footprint wider than 4 texture sizes is shrunk to 4 about its centre, and
 * a centre beyond +-2^20 is moved there: any finite quad takes bounded work.
 * client:  borrowed, must not be NULL.
 * texture: borrowed, must not be NULL; bound on this client.
 * filter:  borrowed, must not be NULL; ASCII case is ignored; anything else
 *          is VTEX_ERR_UNKNOWN_FILTER (never a silent default):
 *            "point" ("closest", "nearest"): the texel under the centre;
 *            "bilinear" ("linear"): bilinear at the centre;
 *            "trilinear" ("mipmap"): bilinear on two levels, blended;
 *              these three read the level where the quad's LONGER axis
 *              spans a texel (isotropic: they blur rather than alias);
 *            "box" ("disk"): the mean over the quad's area, anisotropic;
 *            "gaussian" ("ewa", "radial-bspline"): elliptical weighted
 *              average, Gaussian weights over the quad's ellipse (the
 *              RenderMan default); box and gaussian read the level where
 *              the SHORTER axis (widened to major / max_anisotropy) spans
 *              one to two texels;
 *            "reference": the exact mean over the quad, supersampled eight
 *              to sixteen times finer; slow, for measuring the others.
 *          No filter reads past the texture's deepest level.
 * n:       number of quads; 0 is valid (nothing is read or written, and the
 *          pointers may then be NULL).
 * quads:   borrowed, 8*n doubles: for each quad its four corners
 *          u0 v0 u1 v1 u2 v2 u3 v3 in order around the quad (either winding).
 *          Corners may lie outside [0,1] (wrap modes apply). Must not be NULL
 *          when n > 0.
 * rgba:    borrowed, room for 4*n floats, written: premultiplied, linear-light
 *          R G B A in [0,1] (see "Results" above). Must not be NULL when
 *          n > 0; must not overlap quads.
 * A quad with a NaN or infinite coordinate gives (0,0,0,0) and is counted in
 * vtex_stats.nonfinite_lookups; it does not fail the batch. Degenerate quads
 * (zero area, collinear corners, self-intersecting), quads larger than the
 * texture and quads far outside it give finite values, with work bounded per
 * quad. On failure every result is (0,0,0,0).
 * Thread-safe: threads may look up concurrently (they share the cache).
 * Errors: VTEX_ERR_DEADLINE, VTEX_ERR_CONNECT, VTEX_ERR_FORKED, ... */
vtex_status vtex_lookup_quads(vtex_client *client, const vtex_texture *texture, const char *filter,
                              size_t n, const double *quads, float *rgba);

/* As vtex_lookup_quads, for points with screen-space derivatives (as OSL and
 * OpenImageIO pass them): the footprint is the parallelogram centred on
 * (u, v) spanned by (du/dx, dv/dx) and (du/dy, dv/dy).
 * uv:     borrowed, 2*n doubles: u v per point. Must not be NULL when n > 0.
 * derivs: borrowed, 4*n doubles: du/dx dv/dx du/dy dv/dy per point. Must not
 *         be NULL when n > 0.
 * rgba:   as in vtex_lookup_quads. A NaN/Inf point or derivative: (0,0,0,0). */
vtex_status vtex_lookup_derivs(vtex_client *client, const vtex_texture *texture, const char *filter,
                               size_t n, const double *uv, const double *derivs, float *rgba);

/* Fills *out with the default lookup options (linear output, width 1, the
 * client's anisotropy cap). out: borrowed, must not be NULL. Thread-safe. */
vtex_status vtex_lookup_options_default(vtex_lookup_options *out);

/* vtex_lookup_quads and vtex_lookup_derivs with options.
 * options: borrowed, may be NULL (the defaults); struct_size must match, and
 *          a bad field (unknown output, width negative or not finite) is
 *          VTEX_ERR_INVALID with every result (0,0,0,0).
 * Everything else as in vtex_lookup_quads / vtex_lookup_derivs. */
vtex_status vtex_lookup_quads_with(vtex_client *client, const vtex_texture *texture,
                                   const char *filter, const vtex_lookup_options *options,
                                   size_t n, const double *quads, float *rgba);
vtex_status vtex_lookup_derivs_with(vtex_client *client, const vtex_texture *texture,
                                    const char *filter, const vtex_lookup_options *options,
                                    size_t n, const double *uv, const double *derivs,
                                    float *rgba);

/* Copies the client's counters into *out.
 * client: borrowed, must not be NULL. out: must not be NULL. Thread-safe. */
vtex_status vtex_get_stats(vtex_client *client, vtex_stats *out);

/* The message of the calling thread's most recent failed call, or "" after
 * a successful one. Never NULL. The string belongs to the library and stays
 * valid until the calling thread's next vtex call. Thread-safe (per thread). */
const char *vtex_last_error(void);

/* A status's name ("VTEX_ERR_DEADLINE"), or "unknown status". Never NULL;
 * static storage. Thread-safe. */
const char *vtex_status_name(vtex_status status);

#ifdef __cplusplus
}
#endif

#endif /* VTEX_H */
