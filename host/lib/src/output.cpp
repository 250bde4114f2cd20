// Meshes, point lists and the workspace report; every file goes through write_file_atomic.
#include "endless/host/output.hpp"

#include <sys/resource.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "endless/host/error.hpp"

namespace endless
{

namespace
{

void put_u32(std::string &out, uint32_t v)
{
    for (int b = 0; b < 4; b++) {
        out.push_back(static_cast<char>((v >> (8 * b)) & 0xffu));
    }
}

void put_f32(std::string &out, double v)
{
    const float f = static_cast<float>(v);
    uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    put_u32(out, u); // STL is little-endian whatever the host
}

std::string num(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

nlohmann::ordered_json vec3(const Eigen::Vector3d &v)
{
    return {v.x(), v.y(), v.z()};
}

nlohmann::ordered_json wrench(const Wrench &w)
{
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (int k = 0; k < 6; k++) {
        a.push_back(w[k]);
    }
    return a;
}

void check_mesh(const std::string &path, const Mesh &mesh)
{
    const long nv = static_cast<long>(mesh.vertices.size());
    for (const auto &t : mesh.triangles) {
        for (int k = 0; k < 3; k++) {
            if (t[k] < 0 || t[k] >= nv) {
                throw Error(path + ": triangle index " + std::to_string(t[k]) + " outside the " +
                            std::to_string(nv) + " vertices");
            }
        }
    }
}

} // namespace

void write_stl(const std::string &path, const Mesh &mesh, const std::string &name)
{
    check_mesh(path, mesh);
    if (mesh.triangles.size() > 0xffffffffu) {
        throw Error(path + ": too many triangles for STL");
    }
    std::string out;
    out.reserve(84 + 50 * mesh.triangles.size());
    // a binary STL header must not start with "solid" (readers would take it for ASCII)
    std::string header = "endless mesh: " + name;
    header.resize(80, ' ');
    out += header;
    put_u32(out, static_cast<uint32_t>(mesh.triangles.size()));
    for (const auto &t : mesh.triangles) {
        const Eigen::Vector3d &a = mesh.vertices[static_cast<size_t>(t[0])];
        const Eigen::Vector3d &b = mesh.vertices[static_cast<size_t>(t[1])];
        const Eigen::Vector3d &c = mesh.vertices[static_cast<size_t>(t[2])];
        Eigen::Vector3d nrm = (b - a).cross(c - a);
        const double len = nrm.norm();
        nrm = len > 0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d::Zero();
        const Eigen::Vector3d *four[4] = {&nrm, &a, &b, &c};
        for (const Eigen::Vector3d *v : four) {
            for (int k = 0; k < 3; k++) {
                put_f32(out, (*v)[k]);
            }
        }
        out.push_back('\0'); // attribute byte count
        out.push_back('\0');
    }
    write_file_atomic(path, out);
}

void write_ply(const std::string &path, const Mesh &mesh)
{
    check_mesh(path, mesh);
    std::string out;
    out.reserve(64 * (mesh.vertices.size() + mesh.triangles.size()) + 256);
    out += "ply\nformat ascii 1.0\ncomment endless workspace mesh, metres\n";
    out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
    out += "property double x\nproperty double y\nproperty double z\n";
    out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
    out += "property list uchar int vertex_indices\nend_header\n";
    for (const auto &v : mesh.vertices) {
        out += num(v.x()) + " " + num(v.y()) + " " + num(v.z()) + "\n";
    }
    for (const auto &t : mesh.triangles) {
        out += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " +
               std::to_string(t[2]) + "\n";
    }
    write_file_atomic(path, out);
}

void write_points_csv(const std::string &path, const std::vector<Eigen::Vector3d> &points)
{
    std::string out = "x_m,y_m,z_m\n";
    out.reserve(out.size() + 40 * points.size());
    for (const auto &p : points) {
        out += num(p.x()) + "," + num(p.y()) + "," + num(p.z()) + "\n";
    }
    write_file_atomic(path, out);
}

std::string workspace_report_json(const Robot &robot, const WorkspaceSpec &spec,
                                  const WorkspaceResult &result)
{
    using json = nlohmann::ordered_json;
    json j;
    double fmin = 0, fmax = 0;
    if (!robot.cables.empty()) {
        fmin = robot.cables.front().f_min;
        fmax = robot.cables.front().f_max;
        for (const auto &c : robot.cables) {
            fmin = std::min(fmin, c.f_min);
            fmax = std::max(fmax, c.f_max);
        }
    }
    j["robot"] = {{"name", robot.name},
                  {"cables", robot.cables.size()},
                  {"f_min_n", fmin},
                  {"f_max_n", fmax}};
    j["method"] = method_name(spec.method);
    if (spec.method == Method::dykstra) {
        j["dykstra"] = {{"tolerance", spec.dykstra.tolerance},
                        {"max_iterations", spec.dykstra.max_iterations}};
    }
    j["orientations"] = {{"spec", spec.orientations.spec},
                         {"count", spec.orientations.items.size()}};
    j["criterion"] = spec.criterion == Criterion::total ? "total" : "inclusion";
    if (spec.min_stiffness_npm > 0) {
        j["min_stiffness_npm"] = spec.min_stiffness_npm;
    }
    if (spec.max_sag_m > 0) {
        j["max_sag_m"] = spec.max_sag_m;
    }
    j["wrench_set"] = {{"lo", wrench(spec.wrenches.lo)},
                       {"hi", wrench(spec.wrenches.hi)},
                       {"vertices", spec.wrenches.vertices().size()}};
    j["workspace"] = result.method_used;
    if (result.method_used == "hull") {
        const HullSpec &h = result.hull_spec;
        j["hull"] = {{"depth", h.depth},
                     {"vertices", result.mesh.vertices.size()},
                     {"triangles", result.mesh.triangles.size()},
                     {"tolerance_m", h.tolerance},
                     {"center", vec3(h.center)},
                     {"max_radius_m", h.max_radius}};
    } else {
        const GridSpec &g = result.grid_spec;
        const long cells =
            static_cast<long>(result.grid_dims.x()) * result.grid_dims.y() * result.grid_dims.z();
        j["grid"] = {{"cell_m", g.cell},
                     {"box", {{"min", vec3(g.box.min)}, {"max", vec3(g.box.max)}}},
                     {"dims", {result.grid_dims.x(), result.grid_dims.y(), result.grid_dims.z()}},
                     {"cells", cells},
                     {"early_exit", g.early_exit}};
    }
    j["volume_m3"] = result.volume_m3;
    j["bbox"] = {{"min", vec3(result.bbox.min)}, {"max", vec3(result.bbox.max)}};
    j["poses_tested"] = result.poses_tested;
    j["evaluations"] = result.evaluations;
    j["feasible_points"] = result.feasible_points;
    j["dykstra_nonconverged"] = result.dykstra_nonconverged;
    j["seconds"] = result.seconds;
    j["cpu_seconds"] = result.cpu_seconds;
    j["threads"] = result.threads;
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    j["peak_rss_kb"] = static_cast<long>(ru.ru_maxrss); // kilobytes on Linux
    return j.dump(2) + "\n";
}

} // namespace endless
