// The heat equation of solver.c through the C++ wrapper (tetcast.hpp): the same grid, the
// same arithmetic in the same order, so its frames equal the C example's.
//
// Usage: solver_cpp SCENE.json OUTDIR [STEPS]
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "tetcast.hpp"

namespace {

const int N = 16, NP1 = N + 1;
const double ALPHA = 0.125;

std::size_t vid(int i, int j, int k) { return std::size_t(i) + NP1 * (std::size_t(j) + NP1 * std::size_t(k)); }

void write_raw(const std::string &path, const std::vector<float> &rgba) {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char *>(rgba.data()), std::streamsize(rgba.size() * sizeof(float)));
    if (!f) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char **argv) try {
    if (argc < 3) {
        std::cerr << "usage: " << argv[0] << " SCENE.json OUTDIR [STEPS]\n";
        return 2;
    }
    std::ifstream in(argv[1]);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string scene = ss.str(), outdir = argv[2];
    const int steps = argc > 3 ? std::atoi(argv[3]) : 10;

    std::vector<double> pts;
    for (int k = 0; k < NP1; k++)
        for (int j = 0; j < NP1; j++)
            for (int i = 0; i < NP1; i++)
                for (int x : {i, j, k}) pts.push_back(-1.0 + 2.0 * x / N);
    static const int perm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    std::vector<std::uint32_t> tets;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                for (int s = 0; s < 6; s++) {
                    int c[3] = {i, j, k};
                    std::uint32_t v[4] = {std::uint32_t(vid(i, j, k)), 0, 0, 0};
                    for (int a = 0; a < 3; a++) {
                        c[perm[s][a]] += 1;
                        v[a + 1] = std::uint32_t(vid(c[0], c[1], c[2]));
                    }
                    if (s >= 3) std::swap(v[2], v[3]);
                    tets.insert(tets.end(), v, v + 4);
                }
    const std::size_t np = pts.size() / 3;
    std::vector<double> T(np), Tn(np);
    for (std::size_t p = 0; p < np; p++) {
        double dx = pts[3 * p] - 0.3, dy = pts[3 * p + 1] - 0.2, dz = pts[3 * p + 2] - 0.1;
        double r2 = dx * dx + dy * dy + dz * dz;
        T[p] = r2 < 0.36 ? 1.0 - r2 / 0.36 : 0.0;
    }

    tetcast::Mesh mesh(pts, tets);  // freed when it goes out of scope
    mesh.add_point_field("T", T);
    const tetcast::Size size = tetcast::scene_size(scene);
    std::vector<float> rgba;
    for (int step = 0; step <= steps; step++) {
        if (step > 0) {
            for (int k = 0; k < NP1; k++)
                for (int j = 0; j < NP1; j++)
                    for (int i = 0; i < NP1; i++) {
                        std::size_t p = vid(i, j, k);
                        double s = 0.0;
                        if (i > 0) s += T[vid(i - 1, j, k)] - T[p];
                        if (i < N) s += T[vid(i + 1, j, k)] - T[p];
                        if (j > 0) s += T[vid(i, j - 1, k)] - T[p];
                        if (j < N) s += T[vid(i, j + 1, k)] - T[p];
                        if (k > 0) s += T[vid(i, j, k - 1)] - T[p];
                        if (k < N) s += T[vid(i, j, k + 1)] - T[p];
                        Tn[p] = T[p] + ALPHA * s;
                    }
            T.swap(Tn);
            mesh.set_field("T", T);
        }
        mesh.render(scene, rgba);
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%02d.png", step);
        tetcast::write_png(outdir + name, rgba, size);
        if (step == 0) write_raw(outdir + "/frame_first.raw", rgba);
        if (step == steps) write_raw(outdir + "/frame_last.raw", rgba);
    }
    // Errors are exceptions carrying the library's message.
    try {
        mesh.set_field("T", std::vector<double>(3, 0.0));
        std::cerr << "solver (C++): a wrong field length was accepted\n";
        return 1;
    } catch (const tetcast::Error &e) {
        if (e.code() != TETCAST_ERR_INVALID) return 1;
    }
    std::cout << "solver (C++): " << steps << " steps, " << np << " points, " << mesh.num_tets() << " tets, "
              << size.width << "x" << size.height << " frames in " << outdir << "\n";
    return 0;
} catch (const std::exception &e) {
    std::cerr << "solver (C++): " << e.what() << "\n";
    return 1;
}
