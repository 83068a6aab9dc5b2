// tetcast.hpp: a C++11 wrapper of the C ABI (tetcast.h), header only.
//
// tetcast::Mesh owns one tetcast_mesh (unique ownership: movable, not copyable; freed by
// the destructor). Every failure throws tetcast::Error, a std::runtime_error carrying
// tetcast_last_error()'s message and the TETCAST_ERR_* code. Thread safety as in
// tetcast.h: const member functions may run concurrently on one Mesh, others need it alone.
#ifndef TETCAST_HPP
#define TETCAST_HPP

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tetcast.h"

namespace tetcast {

/// A failed call: what() is the library's one-line message, code() the TETCAST_ERR_* code.
class Error : public std::runtime_error {
  public:
    Error(int code, const std::string &message) : std::runtime_error(message), code_(code) {}
    int code() const noexcept { return code_; }

  private:
    int code_;
};

/// Throw tetcast::Error when `rc` is not TETCAST_OK.
inline void check(int rc) {
    if (rc != TETCAST_OK) throw Error(rc, tetcast_last_error());
}

/// An image size in pixels.
struct Size {
    std::uint32_t width;
    std::uint32_t height;
};

/// The image size of a scene (JSON text).
inline Size scene_size(const std::string &scene_json) {
    Size s{0, 0};
    check(tetcast_scene_size(scene_json.c_str(), &s.width, &s.height));
    return s;
}

/// A straight linear RGBA colour, each in [0, 1].
struct Rgba {
    float r, g, b, a;
};

/// The background of a scene (JSON text, complete or partial: without "background", the
/// automatic scene's).
inline Rgba scene_background(const std::string &scene_json) {
    float c[4] = {0, 0, 0, 0};
    check(tetcast_scene_background(scene_json.c_str(), c));
    return Rgba{c[0], c[1], c[2], c[3]};
}

/// Axis-aligned bounds in the mesh's units.
struct Bounds {
    double lo[3];
    double hi[3];
};

/// Write width × height × 4 premultiplied floats as PNG over `background` (straight RGBA;
/// nullptr: opaque black; scene_background() gives a scene's).
inline void write_png(const std::string &path, const std::vector<float> &rgba, Size size,
                      const float background[4] = nullptr) {
    if (rgba.size() < std::size_t(size.width) * size.height * 4)
        throw Error(TETCAST_ERR_TOO_SMALL, "write_png: the buffer is smaller than the image");
    check(tetcast_write_png(path.c_str(), rgba.data(), size.width, size.height, background));
}

/// A validated tetrahedral mesh with its fields (see tetcast.h for numbering and units).
class Mesh {
  public:
    /// From n × 3 coordinates and m × 4 point ids (copied).
    Mesh(const double *points, std::size_t n_points, const std::uint32_t *tets, std::size_t n_tets) {
        check(tetcast_mesh_new(points, n_points, tets, n_tets, &m_));
    }
    /// From flat arrays: points.size() / 3 points, tets.size() / 4 tets.
    Mesh(const std::vector<double> &points, const std::vector<std::uint32_t> &tets)
        : Mesh(points.data(), points.size() / 3, tets.data(), tets.size() / 4) {
        if (points.size() % 3 != 0 || tets.size() % 4 != 0) {
            tetcast_mesh_free(m_);
            m_ = nullptr;
            throw Error(TETCAST_ERR_INVALID, "Mesh: points.size() must be a multiple of 3, tets.size() of 4");
        }
    }
    /// Single-precision coordinates.
    Mesh(const std::vector<float> &points, const std::vector<std::uint32_t> &tets) {
        if (points.size() % 3 != 0 || tets.size() % 4 != 0)
            throw Error(TETCAST_ERR_INVALID, "Mesh: points.size() must be a multiple of 3, tets.size() of 4");
        check(tetcast_mesh_new_f32(points.data(), points.size() / 3, tets.data(), tets.size() / 4, &m_));
    }
    /// Read a mesh file (any format the tetcast command reads).
    static Mesh read(const std::string &path) {
        tetcast_mesh *m = nullptr;
        check(tetcast_mesh_read(path.c_str(), &m));
        return Mesh(m);
    }

    Mesh(const Mesh &) = delete;
    Mesh &operator=(const Mesh &) = delete;
    Mesh(Mesh &&o) noexcept : m_(o.m_) { o.m_ = nullptr; }
    Mesh &operator=(Mesh &&o) noexcept {
        if (this != &o) {
            tetcast_mesh_free(m_);
            m_ = o.m_;
            o.m_ = nullptr;
        }
        return *this;
    }
    ~Mesh() { tetcast_mesh_free(m_); }

    /// Points of the input (tuples of a point field).
    std::size_t num_points() const { return count(tetcast_mesh_num_points); }
    /// Cells of the input (tuples of a cell field).
    std::size_t num_cells() const { return count(tetcast_mesh_num_cells); }
    /// Tets after splitting the input's cells.
    std::size_t num_tets() const { return count(tetcast_mesh_num_tets); }

    /// Add or replace a point field: num_points() × components values.
    void add_point_field(const std::string &name, const std::vector<double> &values, std::size_t components = 1) {
        check(tetcast_mesh_add_point_field_components(m_, name.c_str(), values.data(), values.size(), components));
    }
    /// Add or replace a cell field: num_cells() × components values.
    void add_cell_field(const std::string &name, const std::vector<double> &values, std::size_t components = 1) {
        check(tetcast_mesh_add_cell_field_components(m_, name.c_str(), values.data(), values.size(), components));
    }
    /// New values for an existing field (same shape); the topology is kept.
    void set_field(const std::string &name, const double *values, std::size_t n_values) {
        check(tetcast_mesh_set_field(m_, name.c_str(), values, n_values));
    }
    void set_field(const std::string &name, const std::vector<double> &values) {
        set_field(name, values.data(), values.size());
    }

    /// The axis-aligned bounds of the points.
    Bounds bounds() const {
        Bounds b;
        check(tetcast_mesh_bounds(m_, b.lo, b.hi));
        return b;
    }
    /// The automatic scene as JSON text: `width` × `height` pixels (0 × 0: 512 × 512), the
    /// field `field` (empty: the default field).
    std::string default_scene(std::uint32_t width = 0, std::uint32_t height = 0,
                              const std::string &field = std::string()) const {
        const char *f = field.empty() ? nullptr : field.c_str();
        std::size_t need = 0;
        int rc = tetcast_default_scene(m_, width, height, f, nullptr, 0, &need);
        if (rc != TETCAST_ERR_TOO_SMALL) check(rc);
        std::vector<char> text(need);
        check(tetcast_default_scene(m_, width, height, f, text.data(), text.size(), nullptr));
        return std::string(text.data());
    }

    /// Render a scene (JSON text, complete or partial: the keys it leaves out come from the
    /// automatic scene) into `rgba` (resized to width × height × 4 floats).
    void render(const std::string &scene_json, std::vector<float> &rgba) const {
        Size s = scene_size(scene_json);
        rgba.resize(std::size_t(s.width) * s.height * 4);
        check(tetcast_render(m_, scene_json.c_str(), rgba.data(), rgba.size()));
    }
    /// Render a scene into a new buffer.
    std::vector<float> render(const std::string &scene_json) const {
        std::vector<float> rgba;
        render(scene_json, rgba);
        return rgba;
    }

    /// The C handle (still owned by this object).
    const tetcast_mesh *get() const noexcept { return m_; }
    tetcast_mesh *get() noexcept { return m_; }

  private:
    explicit Mesh(tetcast_mesh *m) noexcept : m_(m) {}
    std::size_t count(int (*f)(const tetcast_mesh *, std::size_t *)) const {
        std::size_t n = 0;
        check(f(m_, &n));
        return n;
    }
    tetcast_mesh *m_ = nullptr;
};

}  // namespace tetcast

#endif  // TETCAST_HPP
