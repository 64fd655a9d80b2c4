// VTK XML PolyData (.vtp), ASCII: the particles as points with data, the walls as
// polygons. Format version 0.1, which every VTK reader takes: cell offsets are the
// running end of each cell's connectivity.
#include <cmath>
#include <string>
#include <vector>

#include "error.hpp"
#include "io.hpp"

namespace gran {

namespace {

constexpr int kTubeSides = 64;

// <DataArray> with one line per item; item(k) prints item k's values and the newline.
template <class Item>
void data_array(AtomicFile &out, const char *type, const char *name, int components, size_t count,
                Item &&item) {
    out.print("<DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"ascii\">\n", type, name,
              components);
    for (size_t k = 0; k < count; ++k) item(k);
    out.print("</DataArray>\n");
}

void begin(AtomicFile &out, size_t points, size_t verts, size_t polys) {
    out.print("<?xml version=\"1.0\"?>\n"
              "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n"
              "<Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"%zu\" NumberOfLines=\"0\" "
              "NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n",
              points, verts, polys);
}

void end(AtomicFile &out) { out.print("</Piece>\n</PolyData>\n</VTKFile>\n"); }

void vector3(AtomicFile &out, const double *v) { out.print("%.17g %.17g %.17g\n", v[0], v[1], v[2]); }

} // namespace

void write_vtk(const System &sys, const std::string &path) {
    const Particles &p = sys.particles();
    std::vector<size_t> order(p.size()); // storage index of each particle, in id order
    p.in_id_order([&](size_t k, size_t i) { order[k] = i; });
    const size_t n = order.size();

    AtomicFile out(path);
    begin(out, n, n, 0);
    out.print("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    data_array(out, "Int64", "id", 1, n, [&](size_t k) { out.print("%lld\n", static_cast<long long>(p.id[order[k]])); });
    data_array(out, "Int32", "type", 1, n, [&](size_t k) { out.print("%d\n", static_cast<int>(p.type_of(order[k]))); });
    data_array(out, "Float64", "radius", 1, n, [&](size_t k) { out.print("%.17g\n", p.radius[order[k]]); });
    data_array(out, "Float64", "velocity", 3, n, [&](size_t k) { vector3(out, &p.v[3 * order[k]]); });
    data_array(out, "Float64", "angular_velocity", 3, n, [&](size_t k) { vector3(out, &p.omega[3 * order[k]]); });
    data_array(out, "Float64", "force", 3, n, [&](size_t k) { vector3(out, &p.force[3 * order[k]]); });
    out.print("</PointData>\n<Points>\n");
    data_array(out, "Float64", "Points", 3, n, [&](size_t k) {
        double x[3];
        int32_t image[3];
        sys.wrapped(order[k], x, image);
        vector3(out, x);
    });
    out.print("</Points>\n<Verts>\n");
    data_array(out, "Int64", "connectivity", 1, n, [&](size_t k) { out.print("%zu\n", k); });
    data_array(out, "Int64", "offsets", 1, n, [&](size_t k) { out.print("%zu\n", k + 1); });
    out.print("</Verts>\n");
    end(out);
    out.commit();
}

void write_vtk_walls(const System &sys, const std::string &path, const double lo[3], const double hi[3]) {
    // every wall as points and polygons (quads and triangles), each polygon with its wall
    std::vector<double> points;
    std::vector<std::vector<size_t>> polys;
    std::vector<int> wall_of;
    const auto point = [&](double a0, double a1, double a2, int axis) { // a0 along axis, then cyclic
        double x[3];
        x[axis] = a0;
        x[(axis + 1) % 3] = a1;
        x[(axis + 2) % 3] = a2;
        points.insert(points.end(), x, x + 3);
        return points.size() / 3 - 1;
    };
    for (size_t w = 0; w < sys.wall_count(); ++w) {
        const Wall &wall = sys.wall(static_cast<int>(w));
        double disp[3], vel[3];
        wall.motion(sys.current_time(), disp, vel);
        const int a = wall.axis, b = (a + 1) % 3, c = (a + 2) % 3;
        if (wall.shape == Wall::Shape::plane) {
            const double at = wall.position + disp[a];
            if (at < lo[a] || at > hi[a]) continue; // misses the region
            polys.push_back({point(at, lo[b], lo[c], a), point(at, hi[b], lo[c], a), point(at, hi[b], hi[c], a),
                             point(at, lo[b], hi[c], a)});
            wall_of.push_back(static_cast<int>(w));
        } else {
            const double cb = wall.center[0] + disp[b], cc = wall.center[1] + disp[c];
            const size_t first = points.size() / 3;
            for (int k = 0; k < kTubeSides; ++k) {
                const double angle = 2.0 * M_PI * k / kTubeSides;
                const double pb = cb + wall.radius * std::cos(angle), pc = cc + wall.radius * std::sin(angle);
                point(lo[a], pb, pc, a); // 2k: the low end
                point(hi[a], pb, pc, a); // 2k + 1: the high end
            }
            for (size_t k = 0; k < kTubeSides; ++k) {
                const size_t l0 = first + 2 * k, h0 = l0 + 1;
                const size_t l1 = first + 2 * ((k + 1) % kTubeSides), h1 = l1 + 1;
                polys.push_back({l0, l1, h1});
                polys.push_back({l0, h1, h0});
                wall_of.insert(wall_of.end(), 2, static_cast<int>(w));
            }
        }
    }

    AtomicFile out(path);
    const size_t npoints = points.size() / 3;
    begin(out, npoints, 0, polys.size());
    out.print("<CellData Scalars=\"wall\">\n");
    data_array(out, "Int32", "wall", 1, polys.size(), [&](size_t k) { out.print("%d\n", wall_of[k]); });
    out.print("</CellData>\n<Points>\n");
    data_array(out, "Float64", "Points", 3, npoints, [&](size_t k) { vector3(out, &points[3 * k]); });
    out.print("</Points>\n<Polys>\n");
    data_array(out, "Int64", "connectivity", 1, polys.size(), [&](size_t k) {
        for (size_t j = 0; j < polys[k].size(); ++j) out.print(j ? " %zu" : "%zu", polys[k][j]);
        out.print("\n");
    });
    size_t offset = 0;
    data_array(out, "Int64", "offsets", 1, polys.size(), [&](size_t k) { out.print("%zu\n", offset += polys[k].size()); });
    out.print("</Polys>\n");
    end(out);
    out.commit();
}

} // namespace gran
