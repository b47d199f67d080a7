/*
 * A Reyes-style driver for the vtexture shadeop: the image is cut into
 * buckets of 16 x 16 micropolygons (one pixel each); each bucket is one grid,
 * shaded by init (uniform texture name) -> vtexture over the grid's points ->
 * cleanup. Writes a binary PPM and prints the client's counters.
 *
 *   grid_driver flat|globe WIDTH HEIGHT TEXTURE FILTER OUT.ppm
 *
 * flat:  the texture across the whole image (pixel = texel-aligned quad).
 * globe: an orthographic view of a sphere wearing the texture, tilted 23.5
 *        degrees; micropolygons near the limb are long and thin.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vtex.h"
#include "vtexture.h"

/* IEC 61966-2-1 encoding of a linear value in [0, 1]. */
static double linear_to_srgb(double l) {
    return l <= 0.0031308 ? l * 12.92 : 1.055 * pow(l, 1.0 / 2.4) - 0.055;
}

#define GRID 16
#define PI 3.14159265358979323846

/* Texture coordinates of an image-plane point, or 0 if it misses the sphere. */
static int globe_uv(double x, double y, int w, int h, double *u, double *v) {
    double r = 0.47 * (w < h ? w : h);
    double nx = (x - 0.5 * w) / r, ny = (y - 0.5 * h) / r;
    double d2 = nx * nx + ny * ny;
    if (d2 >= 1.0) {
        /* Corners just off the limb are pulled onto it. */
        if (d2 > 1.2) return 0;
        double s = 0.99999 / sqrt(d2);
        nx *= s;
        ny *= s;
        d2 = nx * nx + ny * ny;
    }
    double nz = sqrt(1.0 - d2);
    double tilt = 23.5 * PI / 180.0;
    double py = -ny * cos(tilt) + nz * sin(tilt);
    double pz = ny * sin(tilt) + nz * cos(tilt);
    double lat = asin(py), lon = atan2(nx, pz) + 0.35;
    *u = lon / (2.0 * PI) + 0.5;
    *v = 0.5 - lat / PI;
    return 1;
}

static int centre_hits_globe(double x, double y, int w, int h) {
    double r = 0.47 * (w < h ? w : h);
    double nx = (x - 0.5 * w) / r, ny = (y - 0.5 * h) / r;
    return nx * nx + ny * ny < 1.0;
}

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: %s flat|globe WIDTH HEIGHT TEXTURE FILTER OUT.ppm\n", argv[0]);
        return 2;
    }
    int globe = strcmp(argv[1], "globe") == 0;
    int w = atoi(argv[2]), h = atoi(argv[3]);
    const char *texture = argv[4], *filter = argv[5], *out_path = argv[6];
    if (w <= 0 || h <= 0) return 2;

    unsigned char *image = calloc((size_t)w * h * 3, 1);
    double quads[GRID * GRID * 8];
    float colour[GRID * GRID * 3], alpha[GRID * GRID];
    int px[GRID * GRID], py[GRID * GRID];
    long grids = 0, failed = 0;

    for (int by = 0; by < h; by += GRID) {
        for (int bx = 0; bx < w; bx += GRID) {
            size_t n = 0;
            for (int y = by; y < by + GRID && y < h; y++) {
                for (int x = bx; x < bx + GRID && x < w; x++) {
                    double *q = &quads[n * 8];
                    const double cx[4] = {0, 1, 1, 0}, cy[4] = {0, 0, 1, 1};
                    if (globe && !centre_hits_globe(x + 0.5, y + 0.5, w, h)) continue;
                    int ok = 1;
                    for (int k = 0; k < 4; k++) {
                        double u = 0.0, v = 0.0;
                        if (globe) {
                            ok &= globe_uv(x + cx[k], y + cy[k], w, h, &u, &v);
                        } else {
                            u = (x + cx[k]) / w;
                            v = (y + cy[k]) / h;
                        }
                        /* Keep the quad on one side of the u seam. */
                        if (k > 0 && u - q[0] > 0.5) u -= 1.0;
                        if (k > 0 && q[0] - u > 0.5) u += 1.0;
                        q[2 * k] = u;
                        q[2 * k + 1] = v;
                    }
                    if (!ok) continue;
                    px[n] = x;
                    py[n] = y;
                    n++;
                }
            }
            if (n == 0) continue;
            /* The grid: uniform init, the shadeop over its points, cleanup. */
            vtexture_grid *g = vtexture_init(texture, filter);
            if (g == NULL) return 1;
            if (vtexture(g, n, quads, colour, alpha) != 0) failed++;
            vtexture_cleanup(g);
            grids++;
            for (size_t i = 0; i < n; i++) {
                unsigned char *p = &image[((size_t)py[i] * w + px[i]) * 3];
                for (int c = 0; c < 3; c++) {
                    /* Premultiplied over black is the colour itself; the
                       shadeop returns linear light, a display wants sRGB. */
                    double value = linear_to_srgb(colour[3 * i + c]) * 255.0 + 0.5;
                    p[c] = (unsigned char)(value < 0 ? 0 : value > 255 ? 255 : value);
                }
            }
        }
    }

    FILE *f = fopen(out_path, "wb");
    if (f == NULL) return 1;
    fprintf(f, "P6\n%d %d\n255\n", w, h);
    fwrite(image, 1, (size_t)w * h * 3, f);
    fclose(f);
    free(image);

    vtex_stats stats;
    if (vtexture_stats(&stats) != 0) return 1;
    printf("grids %ld failed %ld get_tiles_calls %llu tiles_fetched %llu lookups %llu\n", grids, failed,
           (unsigned long long)stats.get_tiles_calls, (unsigned long long)stats.tiles_fetched,
           (unsigned long long)stats.lookups);
    vtexture_shutdown();
    return failed == 0 ? 0 : 1;
}
