/* partial.c: the automatic scene, the bounds and partial scenes called from C (capi/ci.sh
 * compiles it strictly as C99 and runs it; exit status 0 when every check holds).
 *
 * Usage: partial OUT_DIR (a PNG is written there). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tetcast.h"

static int failures = 0;

#define CHECK(cond)                                                                   \
    do {                                                                              \
        if (!(cond)) {                                                                \
            fprintf(stderr, "partial.c:%d: check failed: %s (last error: %s)\n",      \
                    __LINE__, #cond, tetcast_last_error());                           \
            failures++;                                                               \
        }                                                                             \
    } while (0)

/* The last error is one non-empty line. */
static int one_line(void) {
    const char *m = tetcast_last_error();
    return m[0] != '\0' && strchr(m, '\n') == NULL;
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: partial OUT_DIR\n");
        return 2;
    }
    /* One positively oriented tet over [0, 2] x [0, 1] x [-1, 0.5]. */
    const double points[] = {0, 0, -1, 2, 0, -1, 0, 1, -1, 0, 0, 0.5};
    const uint32_t tets[] = {0, 1, 2, 3};
    const double t[] = {0.0, 1.0, 0.5, 0.25};
    tetcast_mesh *m = NULL;
    CHECK(tetcast_mesh_new(points, 4, tets, 1, &m) == TETCAST_OK);
    if (m == NULL) return 1;
    CHECK(tetcast_mesh_add_point_field(m, "T", t, 4) == TETCAST_OK);

    double lo[3], hi[3];
    CHECK(tetcast_mesh_bounds(m, lo, hi) == TETCAST_OK);
    CHECK(lo[0] == 0 && lo[1] == 0 && lo[2] == -1);
    CHECK(hi[0] == 2 && hi[1] == 1 && hi[2] == 0.5);
    CHECK(tetcast_mesh_bounds(m, NULL, hi) == TETCAST_ERR_NULL && one_line());

    /* The automatic scene: ask for the size, then the text. */
    size_t need = 0;
    CHECK(tetcast_default_scene(m, 16, 12, NULL, NULL, 0, &need) == TETCAST_ERR_TOO_SMALL);
    CHECK(need > 2);
    char *json = malloc(need);
    if (json == NULL) return 1;
    CHECK(tetcast_default_scene(m, 16, 12, NULL, json, need, NULL) == TETCAST_OK);
    CHECK(strlen(json) + 1 == need);
    CHECK(strstr(json, "\"field\": \"T\"") != NULL);
    CHECK(tetcast_default_scene(m, 0, 5, NULL, json, need, NULL) == TETCAST_ERR_INVALID && one_line());
    CHECK(tetcast_default_scene(m, 8, 8, "nope", json, need, NULL) == TETCAST_ERR_INVALID && one_line());

    /* The automatic scene renders as given; a partial scene sizes its buffer itself. */
    uint32_t w = 0, h = 0;
    CHECK(tetcast_scene_size(json, &w, &h) == TETCAST_OK && w == 16 && h == 12);
    float *full = calloc(16 * 12 * 4, sizeof(float));
    float *part = calloc(16 * 12 * 4, sizeof(float));
    if (full == NULL || part == NULL) return 1;
    CHECK(tetcast_render(m, json, full, 16 * 12 * 4) == TETCAST_OK);
    const char *partial = "{\"image\": {\"width\": 16, \"height\": 12}, \"mode\": \"mip\"}";
    CHECK(tetcast_scene_size(partial, &w, &h) == TETCAST_OK && w == 16 && h == 12);
    CHECK(tetcast_render(m, partial, part, 16 * 12 * 4) == TETCAST_OK);
    float amax = 0;
    for (int i = 0; i < 16 * 12; i++) amax = fmaxf(amax, part[4 * i + 3]);
    CHECK(amax > 0.01f);
    CHECK(tetcast_scene_size("{}", &w, &h) == TETCAST_OK && w == 512 && h == 512);
    CHECK(tetcast_render(m, "{\"field\": \"nope\"}", part, 16 * 12 * 4) == TETCAST_ERR_INVALID &&
          one_line());

    /* The scene's background, for tetcast_write_png. */
    float bg[4];
    CHECK(tetcast_scene_background("{}", bg) == TETCAST_OK);
    CHECK(fabsf(bg[0] - 0.32f) < 1e-6f && fabsf(bg[1] - 0.34f) < 1e-6f && fabsf(bg[2] - 0.43f) < 1e-6f &&
          bg[3] == 1.0f);
    CHECK(tetcast_scene_background("{\"background\": [1, 1, 1]}", bg) == TETCAST_OK && bg[0] == 1.0f);
    CHECK(tetcast_scene_background(json, bg) == TETCAST_OK);
    char path[4096];
    snprintf(path, sizeof path, "%s/partial.png", argv[1]);
    CHECK(tetcast_write_png(path, full, 16, 12, bg) == TETCAST_OK);

    free(json);
    free(full);
    free(part);
    tetcast_mesh_free(m);
    if (failures) {
        fprintf(stderr, "partial.c: %d checks failed\n", failures);
        return 1;
    }
    printf("partial.c: all checks passed\n");
    return 0;
}
