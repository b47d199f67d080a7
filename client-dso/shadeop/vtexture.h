/*
 * vtexture — a shadeop in the classic DSO shape, built only on vtex.h:
 *
 *   init     once per grid, with the uniform arguments (texture name, filter);
 *   vtexture per micropolygon: a quad in texture space -> colour and alpha;
 *   cleanup  once per grid.
 *
 * A Reyes shading engine runs each operation over all of a grid's points
 * before the next, so the per-point function takes the grid's points
 * together: one call per grid is one lookup batch, i.e. at most one round
 * trip to the daemon. vtexture_point is the one-point form for engines that
 * call per point (a round trip per cache miss).
 *
 * The connection is opened on first use from VTEX_SERVER (or the default)
 * and shared by all threads; in a forked child it is reopened.
 */
#ifndef VTEXTURE_H
#define VTEXTURE_H

#include <stddef.h>

#include "vtex.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct vtexture_grid vtexture_grid;

/* Per grid. filename, filtertype: borrowed, not NULL. Returns NULL on
 * failure (message on stderr); the caller frees with vtexture_cleanup. */
vtexture_grid *vtexture_init(const char *filename, const char *filtertype);

/* Per micropolygon, for n of them: quads = 8*n doubles (four (u,v) corners
 * each, in order around the quad); writes colour = 3*n floats (premultiplied,
 * sRGB-encoded) and alpha = n floats. Returns 0 on success; on failure the
 * outputs are black and transparent and the message is on stderr. */
int vtexture(vtexture_grid *grid, size_t n, const double *quads, float *colour, float *alpha);

/* One micropolygon. */
int vtexture_point(vtexture_grid *grid, const double quad[8], float colour[3], float *alpha);

/* Per grid. grid: owned, may be NULL. */
void vtexture_cleanup(vtexture_grid *grid);

/* The shared connection's counters (0 on success). */
int vtexture_stats(vtex_stats *out);

/* End of the render: closes the shared connection. */
void vtexture_shutdown(void);

#ifdef __cplusplus
}
#endif

#endif
