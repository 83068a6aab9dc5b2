/*
 * A small explicit heat equation rendered by tetcast through its C ABI.
 *
 * The domain [-1, 1]^3 is a grid of N^3 cubes, each split into 6 tets (the Kuhn
 * subdivision around the cube's main diagonal: conforming between cubes). The temperature T
 * lives on the grid points; each step is one explicit diffusion step on the grid graph
 * (T += ALPHA * sum over the point's grid neighbours of (T_neighbour - T), insulated
 * boundary). Every step is rendered to OUTDIR/frame_NN.png.
 *
 * For the tests (capi/ci.sh) it also writes the float RGBA of the first and last frames
 * (frame_first.raw, frame_last.raw: H*W*4 float32, premultiplied, row 0 at the top) and
 * the mesh with its field at those steps as legacy VTK (heat_first.vtk, heat_last.vtk), so
 * that `tetcast render heat_first.vtk --scene SCENE --raw x.npy` can be compared with it.
 *
 * Usage: solver SCENE.json OUTDIR [STEPS]
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tetcast.h"

#define N 16
#define NP1 (N + 1)
#define ALPHA 0.125

static size_t vid(int i, int j, int k) { return (size_t)i + NP1 * ((size_t)j + NP1 * (size_t)k); }

/* Print the library's message and stop. */
static void check(int rc, const char *what) {
    if (rc != TETCAST_OK) {
        fprintf(stderr, "solver: %s failed (code %d): %s\n", what, rc, tetcast_last_error());
        exit(1);
    }
}

static char *read_text(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(1); }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    if (!s || fread(s, 1, (size_t)n, f) != (size_t)n) { perror(path); exit(1); }
    s[n] = 0;
    fclose(f);
    return s;
}

static void write_raw(const char *path, const float *rgba, size_t n) {
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(rgba, sizeof(float), n, f) != n || fclose(f) != 0) { perror(path); exit(1); }
}

/* Legacy VTK, ASCII, with shortest round-trip doubles (%.17g): read back bit for bit. */
static void write_vtk(const char *path, const double *pts, size_t np, const uint32_t *tets, size_t nt,
                      const double *T) {
    FILE *f = fopen(path, "w");
    if (!f) { perror(path); exit(1); }
    fprintf(f, "# vtk DataFile Version 3.0\nheat\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    fprintf(f, "POINTS %zu double\n", np);
    for (size_t p = 0; p < np; p++)
        fprintf(f, "%.17g %.17g %.17g\n", pts[3 * p], pts[3 * p + 1], pts[3 * p + 2]);
    fprintf(f, "CELLS %zu %zu\n", nt, 5 * nt);
    for (size_t t = 0; t < nt; t++)
        fprintf(f, "4 %u %u %u %u\n", tets[4 * t], tets[4 * t + 1], tets[4 * t + 2], tets[4 * t + 3]);
    fprintf(f, "CELL_TYPES %zu\n", nt);
    for (size_t t = 0; t < nt; t++) fprintf(f, "10\n");
    fprintf(f, "POINT_DATA %zu\nSCALARS T double 1\nLOOKUP_TABLE default\n", np);
    for (size_t p = 0; p < np; p++) fprintf(f, "%.17g\n", T[p]);
    if (fclose(f) != 0) { perror(path); exit(1); }
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s SCENE.json OUTDIR [STEPS]\n", argv[0]);
        return 2;
    }
    const char *outdir = argv[2];
    int steps = argc > 3 ? atoi(argv[3]) : 10;
    char *scene = read_text(argv[1]);
    char path[4096];

    /* The grid: points, then 6 positive tets per cube. */
    size_t np = (size_t)NP1 * NP1 * NP1, nt = (size_t)6 * N * N * N;
    double *pts = malloc(3 * np * sizeof(double));
    uint32_t *tets = malloc(4 * nt * sizeof(uint32_t));
    double *T = malloc(np * sizeof(double)), *Tn = malloc(np * sizeof(double));
    for (int k = 0; k < NP1; k++)
        for (int j = 0; j < NP1; j++)
            for (int i = 0; i < NP1; i++) {
                size_t p = vid(i, j, k);
                pts[3 * p] = -1.0 + 2.0 * i / N;
                pts[3 * p + 1] = -1.0 + 2.0 * j / N;
                pts[3 * p + 2] = -1.0 + 2.0 * k / N;
            }
    /* Paths from corner 0 to corner 7 along the axes in the order perm[0], perm[1],
     * perm[2]; odd permutations swap the last two vertices to keep the orientation positive. */
    static const int perm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    size_t t = 0;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                for (int s = 0; s < 6; s++) {
                    int c[3] = {i, j, k};
                    uint32_t v[4];
                    v[0] = (uint32_t)vid(c[0], c[1], c[2]);
                    for (int a = 0; a < 3; a++) {
                        c[perm[s][a]] += 1;
                        v[a + 1] = (uint32_t)vid(c[0], c[1], c[2]);
                    }
                    if (s >= 3) { uint32_t x = v[2]; v[2] = v[3]; v[3] = x; }
                    memcpy(&tets[4 * t++], v, sizeof v);
                }

    /* The initial temperature: a hot ball of radius 0.6 (1 at its centre, 0 outside). */
    for (size_t p = 0; p < np; p++) {
        double dx = pts[3 * p] - 0.3, dy = pts[3 * p + 1] - 0.2, dz = pts[3 * p + 2] - 0.1;
        double r2 = dx * dx + dy * dy + dz * dz;
        T[p] = r2 < 0.36 ? 1.0 - r2 / 0.36 : 0.0;
    }

    tetcast_mesh *mesh = NULL;
    check(tetcast_mesh_new(pts, np, tets, nt, &mesh), "tetcast_mesh_new");
    check(tetcast_mesh_add_point_field(mesh, "T", T, np), "tetcast_mesh_add_point_field");

    uint32_t w, h;
    check(tetcast_scene_size(scene, &w, &h), "tetcast_scene_size");
    size_t len = (size_t)w * h * 4;
    float *rgba = malloc(len * sizeof(float));

    for (int step = 0; step <= steps; step++) {
        if (step > 0) {
            for (int k = 0; k < NP1; k++)
                for (int j = 0; j < NP1; j++)
                    for (int i = 0; i < NP1; i++) {
                        size_t p = vid(i, j, k);
                        double s = 0.0;
                        if (i > 0) s += T[vid(i - 1, j, k)] - T[p];
                        if (i < N) s += T[vid(i + 1, j, k)] - T[p];
                        if (j > 0) s += T[vid(i, j - 1, k)] - T[p];
                        if (j < N) s += T[vid(i, j + 1, k)] - T[p];
                        if (k > 0) s += T[vid(i, j, k - 1)] - T[p];
                        if (k < N) s += T[vid(i, j, k + 1)] - T[p];
                        Tn[p] = T[p] + ALPHA * s;
                    }
            double *x = T; T = Tn; Tn = x;
            /* Same mesh, new values: the topology and its structures are kept. */
            check(tetcast_mesh_set_field(mesh, "T", T, np), "tetcast_mesh_set_field");
        }
        check(tetcast_render(mesh, scene, rgba, len), "tetcast_render");
        snprintf(path, sizeof path, "%s/frame_%02d.png", outdir, step);
        check(tetcast_write_png(path, rgba, w, h, NULL), "tetcast_write_png");
        if (step == 0 || step == steps) {
            const char *tag = step == 0 ? "first" : "last";
            snprintf(path, sizeof path, "%s/frame_%s.raw", outdir, tag);
            write_raw(path, rgba, len);
            snprintf(path, sizeof path, "%s/heat_%s.vtk", outdir, tag);
            write_vtk(path, pts, np, tets, nt, T);
        }
    }
    printf("solver (C): %d steps, %zu points, %zu tets, %ux%u frames in %s\n", steps, np, nt, w, h, outdir);
    tetcast_mesh_free(mesh);
    free(rgba); free(T); free(Tn); free(pts); free(tets); free(scene);
    return 0;
}
