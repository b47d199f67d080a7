/* The vtexture shadeop (see vtexture.h). */
#define _POSIX_C_SOURCE 200809L
#include "vtexture.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "vtex.h"

struct vtexture_grid {
    const vtex_texture *texture;
    char filter[32];
    float *rgba;     /* scratch: 4 floats per point */
    size_t capacity;
};

static pthread_mutex_t connection_lock = PTHREAD_MUTEX_INITIALIZER;
static vtex_client *connection;
static pid_t connection_pid;

/* The shared connection, opened on first use and again in a forked child. */
static vtex_client *shared_client(void) {
    pthread_mutex_lock(&connection_lock);
    if (connection != NULL && connection_pid != getpid()) {
        vtex_close(connection); /* releases nothing of the parent's */
        connection = NULL;
    }
    if (connection == NULL) {
        vtex_client *c = NULL;
        vtex_status s = vtex_connect(NULL, NULL, &c);
        if (s == VTEX_OK) {
            connection = c;
            connection_pid = getpid();
        } else {
            fprintf(stderr, "vtexture: %s: %s\n", vtex_status_name(s), vtex_last_error());
        }
    }
    vtex_client *c = connection;
    pthread_mutex_unlock(&connection_lock);
    return c;
}

vtexture_grid *vtexture_init(const char *filename, const char *filtertype) {
    vtex_client *client = shared_client();
    if (client == NULL || filename == NULL || filtertype == NULL) return NULL;
    vtexture_grid *grid = calloc(1, sizeof *grid);
    if (grid == NULL) return NULL;
    vtex_status s = vtex_bind(client, filename, VTEX_WRAP_DEFAULT, VTEX_WRAP_DEFAULT, &grid->texture);
    if (s != VTEX_OK) {
        fprintf(stderr, "vtexture: %s: %s: %s\n", filename, vtex_status_name(s), vtex_last_error());
        free(grid);
        return NULL;
    }
    snprintf(grid->filter, sizeof grid->filter, "%s", filtertype);
    return grid;
}

int vtexture(vtexture_grid *grid, size_t n, const double *quads, float *colour, float *alpha) {
    if (grid == NULL) return -1;
    if (n > grid->capacity) {
        float *bigger = realloc(grid->rgba, n * 4 * sizeof(float));
        if (bigger == NULL) return -1;
        grid->rgba = bigger;
        grid->capacity = n;
    }
    vtex_status s = vtex_lookup_quads(shared_client(), grid->texture, grid->filter, n, quads, grid->rgba);
    if (s != VTEX_OK) fprintf(stderr, "vtexture: %s: %s\n", vtex_status_name(s), vtex_last_error());
    for (size_t i = 0; i < n; i++) {
        memcpy(&colour[3 * i], &grid->rgba[4 * i], 3 * sizeof(float));
        alpha[i] = grid->rgba[4 * i + 3];
    }
    return s == VTEX_OK ? 0 : -1;
}

int vtexture_point(vtexture_grid *grid, const double quad[8], float colour[3], float *alpha) {
    return vtexture(grid, 1, quad, colour, alpha);
}

void vtexture_cleanup(vtexture_grid *grid) {
    if (grid == NULL) return;
    free(grid->rgba);
    free(grid);
}

int vtexture_stats(vtex_stats *out) {
    vtex_client *client = shared_client();
    return client != NULL && vtex_get_stats(client, out) == VTEX_OK ? 0 : -1;
}

void vtexture_shutdown(void) {
    pthread_mutex_lock(&connection_lock);
    vtex_close(connection);
    connection = NULL;
    pthread_mutex_unlock(&connection_lock);
}
