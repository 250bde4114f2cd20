// Shared pieces of the Python module: numpy output buffers, argument checks with the CLI's
// messages, and the thread pool that runs with the GIL released.
#pragma once

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <exception>
#include <initializer_list>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"

namespace nb = nanobind;

namespace endless::py
{

using Vec3 = std::array<double, 3>;
using Vec6 = std::array<double, 6>;
using Positions = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
template <class T> using Array = nb::ndarray<nb::numpy, T>;
using RowsX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// A numpy array allocated (zeroed) while the GIL is held, filled without it, handed over by
// release().
template <class T> class Out
{
  public:
    explicit Out(std::initializer_list<size_t> shape) : shape_(shape)
    {
        for (size_t s : shape_) {
            n_ *= s;
        }
        p_ = new T[n_ > 0 ? n_ : 1]();
    }
    ~Out() { delete[] p_; }
    Out(const Out &) = delete;
    Out &operator=(const Out &) = delete;
    T *data() { return p_; }
    size_t size() const { return n_; }
    Array<T> release()
    {
        T *p = p_;
        p_ = nullptr;
        nb::capsule owner(p, [](void *q) noexcept { delete[] static_cast<T *>(q); });
        return Array<T>(p, shape_.size(), shape_.data(), owner);
    }

  private:
    std::vector<size_t> shape_;
    size_t n_ = 1;
    T *p_ = nullptr;
};

// A copy of a byte grid (x fastest, dims nx, ny, nz) as a (nz, ny, nx) uint8 array.
Array<uint8_t> grid_array(const std::vector<unsigned char> &grid, const Eigen::Vector3i &dims);
RowsX3 rows(const std::vector<Eigen::Vector3d> &points);
Eigen::Vector3d vec(const Vec3 &v);
Wrench wrench_or(const Robot &robot, const std::optional<Vec6> &w);
// (2, 3): min, max [m]
Eigen::Matrix<double, 2, 3, Eigen::RowMajor> box_rows(const Box &b);
// None: all zero (the robot's frame); else [[x0, y0, z0], [x1, y1, z1]]
Box box_of(const std::optional<std::array<Vec3, 2>> &b, const char *what);
void check_threads(int threads);
DykstraOptions dykstra_options(double tolerance, int iterations);
Criterion parse_criterion(const std::string &name);
// Rz(yaw) Ry(pitch) Rx(roll) of (roll, pitch, yaw) [rad]
Eigen::Matrix3d rotation(const Vec3 &rpy);

// Runs body(begin, end) on `threads` contiguous blocks of [0, n) with the GIL released; the
// first exception of any block is rethrown (with the GIL held again).
template <class Body> void parallel_for(size_t n, int threads, Body &&body)
{
    const size_t t = std::max<size_t>(1, std::min<size_t>(static_cast<size_t>(threads), n));
    std::vector<std::exception_ptr> errors(t);
    {
        nb::gil_scoped_release release;
        auto run = [&](size_t k) {
            try {
                body(n * k / t, n * (k + 1) / t);
            } catch (...) {
                errors[k] = std::current_exception();
            }
        };
        std::vector<std::thread> pool;
        for (size_t k = 1; k < t; k++) {
            pool.emplace_back(run, k);
        }
        run(0);
        for (auto &th : pool) {
            th.join();
        }
    }
    for (auto &e : errors) {
        if (e) {
            std::rethrow_exception(e);
        }
    }
}

void bind_robot(nb::module_ &m);
void bind_pose(nb::module_ &m);
void bind_workspace(nb::module_ &m);
void bind_interference(nb::module_ &m);
void bind_design(nb::module_ &m);

} // namespace endless::py
