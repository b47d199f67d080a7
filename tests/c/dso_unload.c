/*
 * Loads libvtex_client.so with dlopen, uses it, closes the client and
 * unloads the library, three times over: closing must join the library's
 * threads so that unloading is safe.
 *
 *   dso_unload LIBRARY ENDPOINT TEXTURE
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

#include "vtex.h"

#define LOAD(lib, name)                                              \
    __typeof__(&name) p_##name = (__typeof__(&name))dlsym(lib, #name); \
    if (p_##name == NULL) {                                          \
        fprintf(stderr, "missing symbol %s\n", #name);               \
        return 1;                                                    \
    }

static int round_trip(const char *path, const char *endpoint, const char *name, float out[4]) {
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    LOAD(lib, vtex_connect);
    LOAD(lib, vtex_bind);
    LOAD(lib, vtex_lookup_quads);
    LOAD(lib, vtex_close);
    LOAD(lib, vtex_last_error);
    vtex_client *client = NULL;
    const vtex_texture *texture = NULL;
    double quad[8] = {0.25, 0.25, 0.26, 0.25, 0.26, 0.26, 0.25, 0.26};
    if (p_vtex_connect(endpoint, NULL, &client) != VTEX_OK ||
        p_vtex_bind(client, name, VTEX_WRAP_DEFAULT, VTEX_WRAP_DEFAULT, &texture) != VTEX_OK ||
        p_vtex_lookup_quads(client, texture, "box", 1, quad, out) != VTEX_OK) {
        fprintf(stderr, "lookup: %s\n", p_vtex_last_error());
        return 1;
    }
    if (p_vtex_close(client) != VTEX_OK) return 1;
    if (dlclose(lib) != 0) {
        fprintf(stderr, "dlclose: %s\n", dlerror());
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 4) return 2;
    float first[4], again[4];
    if (round_trip(argv[1], argv[2], argv[3], first) != 0) return 1;
    for (int i = 0; i < 2; i++) {
        if (round_trip(argv[1], argv[2], argv[3], again) != 0) return 1;
        if (memcmp(first, again, sizeof first) != 0) {
            fprintf(stderr, "values changed after reloading\n");
            return 1;
        }
    }
    printf("unload: %g %g %g %g after 3 loads\n", first[0], first[1], first[2], first[3]);
    return 0;
}
