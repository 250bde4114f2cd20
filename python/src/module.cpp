// endless._endless: the analysis library of host/lib on numpy arrays (docs/python.md).
#include <sstream>

#include "common.hpp"

namespace endless::py
{

Array<uint8_t> grid_array(const std::vector<unsigned char> &grid, const Eigen::Vector3i &dims)
{
    Out<uint8_t> out({static_cast<size_t>(dims.z()), static_cast<size_t>(dims.y()),
                      static_cast<size_t>(dims.x())});
    std::copy(grid.begin(), grid.begin() + static_cast<long>(std::min(grid.size(), out.size())),
              out.data());
    return out.release();
}

RowsX3 rows(const std::vector<Eigen::Vector3d> &points)
{
    RowsX3 a(static_cast<Eigen::Index>(points.size()), 3);
    for (size_t i = 0; i < points.size(); i++) {
        a.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
    }
    return a;
}

Eigen::Vector3d vec(const Vec3 &v)
{
    return {v[0], v[1], v[2]};
}

Wrench wrench_or(const Robot &robot, const std::optional<Vec6> &w)
{
    if (!w) {
        return robot.wrench;
    }
    Wrench out;
    for (int k = 0; k < 6; k++) {
        if (!std::isfinite((*w)[static_cast<size_t>(k)])) {
            throw InputError("wrench: expected six finite numbers [N, N m]");
        }
        out[k] = (*w)[static_cast<size_t>(k)];
    }
    return out;
}

Eigen::Matrix<double, 2, 3, Eigen::RowMajor> box_rows(const Box &b)
{
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> a;
    a.row(0) = b.min.transpose();
    a.row(1) = b.max.transpose();
    return a;
}

Box box_of(const std::optional<std::array<Vec3, 2>> &b, const char *what)
{
    Box box;
    if (!b) {
        return box;
    }
    box.min = vec((*b)[0]);
    box.max = vec((*b)[1]);
    if (!box.min.allFinite() || !box.max.allFinite() ||
        !(box.min.array() < box.max.array()).all()) {
        throw InputError(std::string(what) + ": expected X0 < X1, Y0 < Y1, Z0 < Z1");
    }
    return box;
}

void check_threads(int threads)
{
    if (threads < 1 || threads > 1024) {
        throw InputError("threads: expected 1 to 1024, found " + std::to_string(threads));
    }
}

DykstraOptions dykstra_options(double tolerance, int iterations)
{
    DykstraOptions d;
    d.tolerance = tolerance;
    d.max_iterations = iterations;
    return d;
}

Criterion parse_criterion(const std::string &name)
{
    if (name == "total") {
        return Criterion::total;
    }
    if (name == "inclusion") {
        return Criterion::inclusion;
    }
    throw InputError("criterion: expected total or inclusion, found '" + name + "'");
}

Eigen::Matrix3d rotation(const Vec3 &rpy)
{
    Orientation o;
    o.roll = rpy[0];
    o.pitch = rpy[1];
    o.yaw = rpy[2];
    return o.R();
}

} // namespace endless::py

NB_MODULE(_endless, m)
{
    using namespace endless;
    m.doc() = "endless: cable-driven parallel robot analysis (the C++ host library on numpy "
              "arrays). SI units throughout: m, rad, N, N m.";
    // Bad input (files, options, specs) raises InputError with the CLI's one-line message;
    // other failures (I/O, a method that failed) raise Error.
    static nb::exception<Error> error(m, "Error", PyExc_RuntimeError);
    static nb::exception<InputError> input_error(m, "InputError", error);
    // The force distribution methods, in the CLI's spelling. The names are parsed by the host
    // library (endless::parse_method), so a method it gains is usable here by name at once;
    // this tuple only lists them.
    m.attr("METHODS") = nb::make_tuple("cf", "icf", "dykstra", "exact", "nearest");
    py::bind_robot(m);
    py::bind_pose(m);
    py::bind_workspace(m);
    py::bind_interference(m);
    py::bind_design(m);
}
