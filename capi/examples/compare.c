/*
 * compare A B TOL: the largest absolute difference between two float32 images, each a .npy
 * (as `tetcast render --raw` writes: format 1.0, '<f4') or a headerless .raw file of
 * float32; fails (exit 1) when the counts differ, when NaNs are not at the same places or
 * when the difference exceeds TOL. Used by capi/ci.sh.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static float *load(const char *path, size_t *n) {
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)size + 1);
    if (!b || fread(b, 1, (size_t)size, f) != (size_t)size) { perror(path); exit(2); }
    fclose(f);
    size_t off = 0;
    size_t len = strlen(path);
    if (len > 4 && strcmp(path + len - 4, ".npy") == 0) {
        if (size < 10 || memcmp(b, "\x93NUMPY\x01\x00", 8) != 0) {
            fprintf(stderr, "%s: not a version 1.0 .npy file\n", path);
            exit(2);
        }
        off = 10 + (size_t)b[8] + 256 * (size_t)b[9];
        b[size] = 0;
        if (off > (size_t)size || !strstr((char *)b + 10, "'descr': '<f4'")) {
            fprintf(stderr, "%s: not a little-endian float32 .npy\n", path);
            exit(2);
        }
    }
    *n = ((size_t)size - off) / 4;
    float *v = malloc(*n * sizeof(float) + 1);
    memcpy(v, b + off, *n * sizeof(float));
    free(b);
    return v;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s A B TOL\n", argv[0]);
        return 2;
    }
    size_t na, nb;
    float *a = load(argv[1], &na), *b = load(argv[2], &nb);
    double tol = atof(argv[3]), worst = 0.0;
    size_t at = 0, differ = 0;
    if (na != nb) {
        fprintf(stderr, "compare: %s has %zu floats, %s has %zu\n", argv[1], na, argv[2], nb);
        return 1;
    }
    for (size_t i = 0; i < na; i++) {
        if (isnan(a[i]) != isnan(b[i])) {
            fprintf(stderr, "compare: float %zu is NaN in only one of %s, %s\n", i, argv[1], argv[2]);
            return 1;
        }
        if (isnan(a[i])) continue;
        double d = fabs((double)a[i] - (double)b[i]);
        differ += a[i] != b[i];
        if (d > worst) { worst = d; at = i; }
    }
    printf("compare: %s vs %s: %zu floats, %zu differ, max |diff| %.3g (at %zu), tolerance %g\n",
           argv[1], argv[2], na, differ, worst, at, tol);
    return worst <= tol ? 0 : 1;
}
