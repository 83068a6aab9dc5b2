/*
 * The per-step cost of a solver's render loop through the C ABI (capi/README.md, "Per-step
 * cost"): median of REPEATS steps of
 *   - render alone (same mesh, same values),
 *   - tetcast_mesh_set_field + render (new values on the same mesh),
 *   - rebuilding the mesh every step + render: tetcast_mesh_read of the file again, and
 *     tetcast_mesh_new from arrays (+ tetcast_mesh_add_point_field) for a grid of about as
 *     many tets built here.
 *
 * Usage: bench MESH SCENE.json [REPEATS]   (the scene's field is the one set each step)
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tetcast.h"

static void check(int rc, const char *what) {
    if (rc != TETCAST_OK) {
        fprintf(stderr, "bench: %s failed (code %d): %s\n", what, rc, tetcast_last_error());
        exit(1);
    }
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* CPU seconds of the whole process (all threads): on a shared machine a steadier measure
 * of the work than wall time. */
static double cpu(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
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

/* The value of the scene's "field" key (a plain string without escapes). */
static char *scene_field(const char *scene) {
    const char *k = strstr(scene, "\"field\"");
    if (!k) { fprintf(stderr, "bench: the scene has no \"field\"\n"); exit(1); }
    const char *a = strchr(strchr(k + 7, ':'), '"') + 1, *b = strchr(a, '"');
    char *name = malloc((size_t)(b - a) + 1);
    memcpy(name, a, (size_t)(b - a));
    name[b - a] = 0;
    return name;
}

/* Values of step s on points with coordinates p: a smooth wave moving with s. */
static void values(double *v, size_t n, const double *p, int s) {
    for (size_t i = 0; i < n; i++) v[i] = 0.5 + 0.5 * sin(3.0 * p[3 * i] + 2.0 * p[3 * i + 1] + 0.3 * s);
}

struct times { double render, set, set_render, rebuild, rebuild_render, cpu_render, cpu_set_render, cpu_rebuild_render; };

static struct times run(tetcast_mesh **mesh, const char *path, const double *pts, size_t np,
                        const uint32_t *tets, size_t nt, const char *scene, const char *field,
                        int reps) {
    uint32_t w, h;
    check(tetcast_scene_size(scene, &w, &h), "tetcast_scene_size");
    size_t len = (size_t)w * h * 4;
    float *rgba = malloc(len * sizeof(float));
    double *v = malloc(np * sizeof(double)), *t = malloc((size_t)reps * sizeof(double));
    double *u = malloc((size_t)reps * sizeof(double)), *q = malloc((size_t)reps * sizeof(double));
    struct times r;
    values(v, np, pts, 0);
    check(tetcast_mesh_add_point_field(*mesh, field, v, np), "add_point_field");
    check(tetcast_render(*mesh, scene, rgba, len), "render (warm-up)");
    for (int i = 0; i < reps; i++) {
        double t0 = now(), c0 = cpu();
        check(tetcast_render(*mesh, scene, rgba, len), "render");
        t[i] = now() - t0;
        q[i] = cpu() - c0;
    }
    r.render = median(t, reps);
    r.cpu_render = median(q, reps);
    for (int i = 0; i < reps; i++) {
        values(v, np, pts, i + 1); /* the solver's step: not timed */
        double t0 = now(), c0 = cpu();
        check(tetcast_mesh_set_field(*mesh, field, v, np), "set_field");
        u[i] = now() - t0;
        check(tetcast_render(*mesh, scene, rgba, len), "render");
        t[i] = now() - t0;
        q[i] = cpu() - c0;
    }
    r.cpu_set_render = median(q, reps);
    r.set = median(u, reps);
    r.set_render = median(t, reps);
    for (int i = 0; i < reps; i++) {
        values(v, np, pts, i + 1);
        double t0 = now(), c0 = cpu();
        tetcast_mesh_free(*mesh);
        *mesh = NULL;
        if (path)
            check(tetcast_mesh_read(path, mesh), "tetcast_mesh_read");
        else
            check(tetcast_mesh_new(pts, np, tets, nt, mesh), "tetcast_mesh_new");
        check(tetcast_mesh_add_point_field(*mesh, field, v, np), "add_point_field");
        u[i] = now() - t0;
        check(tetcast_render(*mesh, scene, rgba, len), "render");
        t[i] = now() - t0;
        q[i] = cpu() - c0;
    }
    r.cpu_rebuild_render = median(q, reps);
    r.rebuild = median(u, reps);
    r.rebuild_render = median(t, reps);
    free(rgba); free(v); free(t); free(u); free(q);
    return r;
}

static void report(const char *what, size_t np, size_t nt, struct times r, const char *rebuild) {
    printf("%s: %zu points, %zu tets          wall       cpu\n", what, np, nt);
    printf("  render alone                    %8.1f ms %8.1f ms\n", 1e3 * r.render, 1e3 * r.cpu_render);
    printf("  set_field + render              %8.1f ms %8.1f ms  (set_field alone: %.1f ms wall)\n",
           1e3 * r.set_render, 1e3 * r.cpu_set_render, 1e3 * r.set);
    printf("  %-31s %8.1f ms %8.1f ms  (rebuild alone: %.1f ms wall)\n", rebuild, 1e3 * r.rebuild_render,
           1e3 * r.cpu_rebuild_render, 1e3 * r.rebuild);
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s MESH SCENE.json [REPEATS]\n", argv[0]);
        return 2;
    }
    char *scene = read_text(argv[2]), *field = scene_field(scene);
    int reps = argc > 3 ? atoi(argv[3]) : 5;
    uint32_t w, h;
    check(tetcast_scene_size(scene, &w, &h), "tetcast_scene_size");
    printf("bench: %ux%u, field '%s', median of %d\n", w, h, field, reps);

    /* The file, read through the ABI. */
    tetcast_mesh *mesh = NULL;
    double t0 = now();
    check(tetcast_mesh_read(argv[1], &mesh), "tetcast_mesh_read");
    double read_s = now() - t0;
    size_t np, nt;
    check(tetcast_mesh_num_points(mesh, &np), "num_points");
    check(tetcast_mesh_num_tets(mesh, &nt), "num_tets");
    double *fp = malloc(3 * np * sizeof(double)); /* the file's points, for the values */
    check(tetcast_mesh_points(mesh, fp, 3 * np), "tetcast_mesh_points");
    struct times f = run(&mesh, argv[1], fp, np, NULL, nt, scene, field, reps);
    free(fp);
    report(argv[1], np, nt, f, "read the file again + render");
    printf("  (first read: %.1f ms)\n", 1e3 * read_s);
    tetcast_mesh_free(mesh);

    /* A grid of about as many tets over [-1, 1]^3, built from arrays. */
    int n = (int)lround(cbrt((double)nt / 6.0)), m = n + 1;
    size_t gp = (size_t)m * m * m, gt = (size_t)6 * n * n * n;
    double *pts = malloc(3 * gp * sizeof(double));
    uint32_t *tets = malloc(4 * gt * sizeof(uint32_t));
    static const int perm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    for (int k = 0; k < m; k++)
        for (int j = 0; j < m; j++)
            for (int i = 0; i < m; i++) {
                size_t p = (size_t)i + m * ((size_t)j + m * (size_t)k);
                pts[3 * p] = -1.0 + 2.0 * i / n;
                pts[3 * p + 1] = -1.0 + 2.0 * j / n;
                pts[3 * p + 2] = -1.0 + 2.0 * k / n;
            }
    size_t t = 0;
    for (int k = 0; k < n; k++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++)
                for (int s = 0; s < 6; s++) {
                    int c[3] = {i, j, k};
                    uint32_t v[4];
                    v[0] = (uint32_t)(i + m * (j + m * k));
                    for (int a = 0; a < 3; a++) {
                        c[perm[s][a]] += 1;
                        v[a + 1] = (uint32_t)(c[0] + m * (c[1] + m * c[2]));
                    }
                    if (s >= 3) { uint32_t x = v[2]; v[2] = v[3]; v[3] = x; }
                    memcpy(&tets[4 * t++], v, sizeof v);
                }
    t0 = now();
    check(tetcast_mesh_new(pts, gp, tets, gt, &mesh), "tetcast_mesh_new");
    double new_s = now() - t0;
    struct times g = run(&mesh, NULL, pts, gp, tets, gt, scene, field, reps);
    report("grid built in C", gp, gt, g, "tetcast_mesh_new + add + render");
    printf("  (first tetcast_mesh_new: %.1f ms)\n", 1e3 * new_s);
    tetcast_mesh_free(mesh);
    free(pts); free(tets); free(scene); free(field);
    return 0;
}
