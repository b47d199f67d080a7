/*
 * Exercises libvtex_client through vtex.h only. Modes:
 *
 *   values ENDPOINT TEXTURE       prints every lookup (inputs and outputs as
 *                                 raw bits) for the test to repeat in Rust
 *   errors ENDPOINT TEXTURE       documented error behaviour
 *   fork ENDPOINT TEXTURE         a forked child gets VTEX_ERR_FORKED, the
 *                                 parent keeps working
 *   unreachable ENDPOINT MS       connecting to nobody fails within MS
 *
 * Exit status 0 when every check held; failures are printed on stderr.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "vtex.h"

static int failures;

#define CHECK(cond, ...)                                                  \
    do {                                                                  \
        if (!(cond)) {                                                    \
            fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                 \
            fprintf(stderr, " (last error: %s)\n", vtex_last_error());    \
            failures++;                                                   \
        }                                                                 \
    } while (0)

static const char *FILTERS[] = {"point", "bilinear", "trilinear", "box", "gaussian"};
#define NFILTERS ((int)(sizeof FILTERS / sizeof FILTERS[0]))

static uint64_t bits64(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static uint32_t bits32(float x) {
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

/* A 16 x 16 grid of slightly sheared quads around (u0, v0), plus hard cases. */
static size_t make_quads(double *q, double u0, double v0, double du, double dv) {
    size_t n = 0;
    for (int j = 0; j < 16; j++) {
        for (int i = 0; i < 16; i++, n++) {
            double u = u0 + i * du, v = v0 + j * dv;
            double c[8] = {u, v, u + du, v + 0.1 * dv, u + 1.1 * du, v + dv, u + 0.05 * du, v + 0.95 * dv};
            memcpy(&q[8 * n], c, sizeof c);
        }
    }
    double hard[][8] = {
        {NAN, 0.5, 0.6, 0.5, 0.6, 0.6, 0.5, 0.6},              /* NaN corner */
        {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5},              /* a point */
        {0.2, 0.2, 0.4, 0.4, 0.6, 0.6, 0.8, 0.8},              /* collinear */
        {-3.0, -2.0, 4.0, -2.0, 4.0, 3.0, -3.0, 3.0},          /* larger than the texture */
        {1.0, 0.25, 1.001, 0.25, 1.001, 0.251, 1.0, 0.251},    /* u exactly 1 */
        {0.999, 0.4, 1.002, 0.4, 1.002, 0.401, 0.999, 0.401},  /* across the seam */
        {0.3, 0.3, 0.3 + 1e-7, 0.3, 0.3 + 1e-7, 0.3 + 1e-7, 0.3, 0.3 + 1e-7}, /* deep */
        {0.1, 0.7, 0.6, 0.7, 0.6, 0.70001, 0.1, 0.70001},      /* anisotropy 10^4 */
        {INFINITY, 0.5, 0.6, 0.5, 0.6, 0.6, 0.5, 0.6},         /* infinite corner */
    };
    size_t extra = sizeof hard / sizeof hard[0];
    memcpy(&q[8 * n], hard, sizeof hard);
    return n + extra;
}

static void print_lookups(const char *tag, const char *filter, size_t n, const double *in, size_t per,
                          const float *rgba) {
    for (size_t i = 0; i < n; i++) {
        printf("%s %s", tag, filter);
        for (size_t k = 0; k < per; k++) printf(" %016llx", (unsigned long long)bits64(in[per * i + k]));
        printf(" |");
        for (int c = 0; c < 4; c++) printf(" %08lx", (unsigned long)bits32(rgba[4 * i + c]));
        printf("\n");
    }
}

static vtex_client *connect_or_die(const char *endpoint) {
    vtex_options options;
    CHECK(vtex_options_default(&options) == VTEX_OK, "defaults");
    options.deadline_ms = 60000;
    vtex_client *client = NULL;
    vtex_status s = vtex_connect(endpoint, &options, &client);
    if (s != VTEX_OK) {
        fprintf(stderr, "connect %s: %s: %s\n", endpoint, vtex_status_name(s), vtex_last_error());
        exit(1);
    }
    return client;
}

static int mode_values(const char *endpoint, const char *name) {
    vtex_client *client = connect_or_die(endpoint);
    const vtex_texture *texture = NULL;
    CHECK(vtex_bind(client, name, VTEX_WRAP_DEFAULT, VTEX_WRAP_DEFAULT, &texture) == VTEX_OK, "bind");
    if (texture == NULL) return 1;
    static double quads[8 * 300];
    static float rgba[4 * 300];
    /* Three regions at three scales: level ~2, ~5, ~9 of the world map. */
    const double regions[][4] = {{0.10, 0.20, 1.0 / 1024, 1.0 / 512},
                                 {0.47, 0.31, 1.0 / 8192, 1.0 / 4096},
                                 {0.72, 0.66, 1.0 / 131072, 1.0 / 65536}};
    for (int r = 0; r < 3; r++) {
        size_t n = make_quads(quads, regions[r][0], regions[r][1], regions[r][2], regions[r][3]);
        for (int f = 0; f < NFILTERS; f++) {
            CHECK(vtex_lookup_quads(client, texture, FILTERS[f], n, quads, rgba) == VTEX_OK, "lookup");
            print_lookups("Q", FILTERS[f], n, quads, 8, rgba);
        }
    }
    /* With options: encoded output, twice the width. */
    vtex_lookup_options options;
    CHECK(vtex_lookup_options_default(&options) == VTEX_OK, "lookup options");
    options.output = VTEX_OUTPUT_ENCODED;
    options.width = 2.0;
    size_t m = make_quads(quads, regions[1][0], regions[1][1], regions[1][2], regions[1][3]);
    for (int f = 0; f < NFILTERS; f++) {
        CHECK(vtex_lookup_quads_with(client, texture, FILTERS[f], &options, m, quads, rgba) == VTEX_OK,
              "lookup with options");
        print_lookups("E", FILTERS[f], m, quads, 8, rgba);
    }
    /* Points with derivatives. */
    double uv[2 * 64], derivs[4 * 64];
    for (int i = 0; i < 64; i++) {
        uv[2 * i] = 0.3 + 0.001 * i;
        uv[2 * i + 1] = 0.4 + 0.0005 * i;
        derivs[4 * i] = 0.0008;
        derivs[4 * i + 1] = 0.0001 * (i % 5);
        derivs[4 * i + 2] = -0.0002;
        derivs[4 * i + 3] = 0.0006 + 0.00001 * i;
    }
    for (int f = 0; f < NFILTERS; f++) {
        CHECK(vtex_lookup_derivs(client, texture, FILTERS[f], 64, uv, derivs, rgba) == VTEX_OK, "derivs");
        for (int i = 0; i < 64; i++) {
            double in[6] = {uv[2 * i], uv[2 * i + 1], derivs[4 * i], derivs[4 * i + 1], derivs[4 * i + 2],
                            derivs[4 * i + 3]};
            print_lookups("D", FILTERS[f], 1, in, 6, &rgba[4 * i]);
        }
    }
    vtex_stats stats;
    CHECK(vtex_get_stats(client, &stats) == VTEX_OK, "stats");
    printf("S batches %llu get_tiles_calls %llu nonfinite %llu\n", (unsigned long long)stats.batches,
           (unsigned long long)stats.get_tiles_calls, (unsigned long long)stats.nonfinite_lookups);
    CHECK(vtex_close(client) == VTEX_OK, "close");
    return failures != 0;
}

static int mode_errors(const char *endpoint, const char *name) {
    CHECK(vtex_abi_version() == VTEX_ABI_VERSION, "abi %u", vtex_abi_version());
    CHECK(strcmp(vtex_status_name(VTEX_ERR_DEADLINE), "VTEX_ERR_DEADLINE") == 0, "name");
    CHECK(strcmp(vtex_status_name(12345), "unknown status") == 0, "unknown status name");
    CHECK(vtex_last_error() != NULL, "last error is never NULL");

    /* NULL where the header forbids it. */
    CHECK(vtex_options_default(NULL) == VTEX_ERR_NULL, "options NULL");
    CHECK(vtex_connect(endpoint, NULL, NULL) == VTEX_ERR_NULL, "connect out NULL");
    CHECK(strstr(vtex_last_error(), "out") != NULL, "message names the argument: %s", vtex_last_error());
    CHECK(vtex_close(NULL) == VTEX_OK, "close(NULL) is a no-op");
    CHECK(*vtex_last_error() == '\0', "success clears the last error");

    vtex_options bad;
    vtex_options_default(&bad);
    bad.struct_size = 4;
    vtex_client *nope = NULL;
    CHECK(vtex_connect(endpoint, &bad, &nope) == VTEX_ERR_INVALID && nope == NULL, "struct_size checked");

    vtex_client *client = connect_or_die(endpoint);
    const vtex_texture *texture = NULL;
    CHECK(vtex_bind(NULL, name, 0, 0, &texture) == VTEX_ERR_NULL, "bind client NULL");
    CHECK(vtex_bind(client, NULL, 0, 0, &texture) == VTEX_ERR_NULL, "bind name NULL");
    CHECK(vtex_bind(client, name, 0, 0, NULL) == VTEX_ERR_NULL, "bind out NULL");
    CHECK(vtex_bind(client, name, 99, 0, &texture) == VTEX_ERR_INVALID, "bad wrap code");
    CHECK(vtex_bind(client, "no-such-texture.svg", 0, 0, &texture) == VTEX_ERR_SERVER, "unknown texture");
    CHECK(strstr(vtex_last_error(), "no-such-texture") != NULL, "message: %s", vtex_last_error());
    CHECK(vtex_bind(client, name, 0, 0, &texture) == VTEX_OK, "bind");
    const vtex_texture *again = NULL;
    CHECK(vtex_bind(client, name, 0, 0, &again) == VTEX_OK && again == texture, "rebinding is the same texture");

    vtex_texture_info info;
    CHECK(vtex_texture_describe(texture, &info) == VTEX_OK, "describe");
    CHECK(info.width == 4096 && info.height == 2048, "canvas %g x %g", info.width, info.height);
    CHECK(info.wrap_u == VTEX_WRAP_PERIODIC && info.wrap_v == VTEX_WRAP_CLAMP, "wraps %d %d", info.wrap_u,
          info.wrap_v);
    CHECK(vtex_texture_describe(NULL, &info) == VTEX_ERR_NULL, "describe NULL");

    double quad[8] = {0.5, 0.5, 0.51, 0.5, 0.51, 0.51, 0.5, 0.51};
    float rgba[4] = {-1, -1, -1, -1};
    CHECK(vtex_lookup_quads(client, texture, "gauss", 1, quad, rgba) == VTEX_ERR_UNKNOWN_FILTER, "unknown filter");
    CHECK(rgba[0] == 0.0f && rgba[1] == 0.0f && rgba[2] == 0.0f && rgba[3] == 0.0f, "a failed lookup writes (0,0,0,0)");
    CHECK(strstr(vtex_last_error(), "gauss") != NULL, "message: %s", vtex_last_error());
    vtex_lookup_options options;
    CHECK(vtex_lookup_options_default(NULL) == VTEX_ERR_NULL, "options NULL");
    CHECK(vtex_lookup_options_default(&options) == VTEX_OK, "options");
    CHECK(options.output == VTEX_OUTPUT_LINEAR && options.width == 1.0, "default options");
    CHECK(vtex_lookup_quads_with(client, texture, "gaussian", NULL, 1, quad, rgba) == VTEX_OK, "NULL options");
    options.output = 7;
    rgba[0] = -1;
    CHECK(vtex_lookup_quads_with(client, texture, "box", &options, 1, quad, rgba) == VTEX_ERR_INVALID, "bad output");
    CHECK(rgba[0] == 0.0f, "a refused lookup writes (0,0,0,0)");
    options.output = VTEX_OUTPUT_LINEAR;
    options.width = -1;
    CHECK(vtex_lookup_quads_with(client, texture, "box", &options, 1, quad, rgba) == VTEX_ERR_INVALID, "bad width");
    options.width = 1;
    options.struct_size = 8;
    CHECK(vtex_lookup_quads_with(client, texture, "box", &options, 1, quad, rgba) == VTEX_ERR_INVALID, "struct size");
    CHECK(vtex_lookup_quads(client, texture, NULL, 1, quad, rgba) == VTEX_ERR_NULL, "filter NULL");
    CHECK(vtex_lookup_quads(client, NULL, "box", 1, quad, rgba) == VTEX_ERR_NULL, "texture NULL");
    CHECK(vtex_lookup_quads(client, texture, "box", 1, NULL, rgba) == VTEX_ERR_NULL, "quads NULL");
    CHECK(vtex_lookup_quads(client, texture, "box", 1, quad, NULL) == VTEX_ERR_NULL, "rgba NULL");
    CHECK(vtex_lookup_quads(client, texture, "box", 0, NULL, NULL) == VTEX_OK, "n = 0 with NULL arrays");
    CHECK(vtex_lookup_derivs(client, texture, "box", 1, NULL, quad, rgba) == VTEX_ERR_NULL, "uv NULL");
    CHECK(vtex_lookup_quads(client, texture, "BOX", 1, quad, rgba) == VTEX_OK, "case ignored");
    CHECK(rgba[3] > 0.99f, "opaque map, alpha %g", rgba[3]);
    CHECK(vtex_set_deadline_ms(client, 0) == VTEX_ERR_INVALID, "zero deadline");
    CHECK(vtex_set_deadline_ms(client, 30000) == VTEX_OK, "deadline");

    /* A texture of another client is refused, not used. */
    vtex_client *other = connect_or_die(endpoint);
    CHECK(vtex_lookup_quads(other, texture, "box", 1, quad, rgba) == VTEX_ERR_INVALID, "foreign texture");
    CHECK(vtex_close(other) == VTEX_OK, "close other");

    vtex_stats stats;
    CHECK(vtex_get_stats(NULL, &stats) == VTEX_ERR_NULL, "stats NULL");
    CHECK(vtex_get_stats(client, &stats) == VTEX_OK && stats.open_calls == 2, "open calls %llu",
          (unsigned long long)stats.open_calls);
    CHECK(vtex_close(client) == VTEX_OK, "close");
    if (failures == 0) printf("errors: all checks held\n");
    return failures != 0;
}

static int mode_fork(const char *endpoint, const char *name) {
    vtex_client *client = connect_or_die(endpoint);
    const vtex_texture *texture = NULL;
    CHECK(vtex_bind(client, name, 0, 0, &texture) == VTEX_OK, "bind");
    static double quads[8 * 300];
    static float before[4 * 300], after[4 * 300], theirs[4 * 300];
    size_t n = make_quads(quads, 0.61, 0.27, 1.0 / 4096, 1.0 / 2048);
    CHECK(vtex_lookup_quads(client, texture, "box", n, quads, before) == VTEX_OK, "parent lookup");

    pid_t child = fork();
    if (child == 0) {
        /* The inherited client refuses, quickly and with a message. */
        float mine[4 * 300];
        vtex_status s = vtex_lookup_quads(client, texture, "box", n, quads, mine);
        CHECK(s == VTEX_ERR_FORKED, "child got %s", vtex_status_name(s));
        CHECK(strstr(vtex_last_error(), "fork") != NULL, "message: %s", vtex_last_error());
        const vtex_texture *t2 = NULL;
        CHECK(vtex_bind(client, name, 0, 0, &t2) == VTEX_ERR_FORKED, "bind in child");
        CHECK(vtex_close(client) == VTEX_OK, "close the inherited client in the child");
        /* A connection of its own works. */
        vtex_client *own = connect_or_die(endpoint);
        CHECK(vtex_bind(own, name, 0, 0, &t2) == VTEX_OK, "child bind");
        CHECK(vtex_lookup_quads(own, t2, "box", n, quads, mine) == VTEX_OK, "child lookup");
        CHECK(memcmp(mine, before, n * 4 * sizeof(float)) == 0, "child's own values equal the parent's");
        CHECK(vtex_close(own) == VTEX_OK, "child close");
        _exit(failures == 0 ? 0 : 1);
    }
    CHECK(child > 0, "fork");
    int status = 0;
    CHECK(waitpid(child, &status, 0) == child, "wait");
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child failed (status %d)", status);
    /* The parent's connection is intact, for data it had and data it had not. */
    CHECK(vtex_lookup_quads(client, texture, "box", n, quads, after) == VTEX_OK, "parent after fork");
    CHECK(memcmp(before, after, n * 4 * sizeof(float)) == 0, "same values after the fork");
    size_t m = make_quads(quads, 0.13, 0.77, 1.0 / 16384, 1.0 / 8192);
    CHECK(vtex_lookup_quads(client, texture, "bilinear", m, quads, theirs) == VTEX_OK, "parent new tiles");
    vtex_stats stats;
    CHECK(vtex_get_stats(client, &stats) == VTEX_OK && stats.get_tiles_calls == 2, "parent fetched twice: %llu",
          (unsigned long long)stats.get_tiles_calls);
    CHECK(vtex_close(client) == VTEX_OK, "close");
    if (failures == 0) printf("fork: all checks held\n");
    return failures != 0;
}

static int mode_unreachable(const char *endpoint, const char *ms) {
    vtex_options options;
    vtex_options_default(&options);
    options.deadline_ms = (uint32_t)atoi(ms);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    vtex_client *client = NULL;
    vtex_status s = vtex_connect(endpoint, &options, &client);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double elapsed_ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) / 1e6;
    CHECK(s == VTEX_ERR_CONNECT || s == VTEX_ERR_DEADLINE, "status %s", vtex_status_name(s));
    CHECK(client == NULL, "no client on failure");
    CHECK(strstr(vtex_last_error(), endpoint) != NULL, "message names the endpoint: %s", vtex_last_error());
    printf("unreachable: %s after %.1f ms: %s\n", vtex_status_name(s), elapsed_ms, vtex_last_error());
    return failures != 0;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s values|errors|fork|unreachable ENDPOINT ARG\n", argv[0]);
        return 2;
    }
    if (strcmp(argv[1], "values") == 0) return mode_values(argv[2], argv[3]);
    if (strcmp(argv[1], "errors") == 0) return mode_errors(argv[2], argv[3]);
    if (strcmp(argv[1], "fork") == 0) return mode_fork(argv[2], argv[3]);
    if (strcmp(argv[1], "unreachable") == 0) return mode_unreachable(argv[2], argv[3]);
    return 2;
}
