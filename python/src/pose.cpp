// Per pose (IK, structure matrix, force distribution, verify, capacity margin) and the same
// vectorised over (N, 3) positions x an orientation set, with the GIL released.
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <memory>

#include "common.hpp"
#include "endless/forces.h"
#include "endless/host/workspace.hpp"
#include "endless/kinematics.h"

namespace endless::py
{

namespace
{

constexpr double k_nan = std::numeric_limits<double>::quiet_NaN();

struct Kinematics {
    Eigen::VectorXd lengths;                                      // (m,) [m]
    RowsX3 unit;                                                  // (m, 3)
    Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor> at; // (6, m)
};

struct Check {
    bool ok = false;
    double residual = 0, worst_excess = 0;
    int worst_cable = -1;
};

struct Batch {
    Array<bool> feasible;
    Array<double> forces, margin;
    Array<int32_t> iterations;
    Array<bool> converged;
};

// The C core's model and data at one pose (host lib's own validation messages).
struct Core {
    endless_model_f64_t model;
    endless_data_f64_t data;
    explicit Core(const Robot &robot) : model(robot.model())
    {
        if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
            throw InputError(robot.name + ": robot model rejected by the core");
        }
    }
    void ik(const Vec3 &r, const Vec3 &rpy)
    {
        const Eigen::Matrix3d R = rotation(rpy);
        endless_pose_f64_t pose;
        for (int i = 0; i < 3; i++) {
            pose.r[i] = r[static_cast<size_t>(i)];
            for (int j = 0; j < 3; j++) {
                pose.R[3 * i + j] = R(i, j);
            }
        }
        const endless_status_t st = endless_ik_f64(&model, &pose, &data);
        if (st != ENDLESS_OK) {
            std::ostringstream s;
            s << "pose (" << r[0] << ", " << r[1] << ", " << r[2] << ") m, rpy (" << rpy[0] << ", "
              << rpy[1] << ", " << rpy[2] << ") rad: " << endless_status_str(st);
            throw InputError(s.str());
        }
    }
};

Kinematics kinematics(const Robot &robot, const Vec3 &r, const Vec3 &rpy)
{
    Core c(robot);
    c.ik(r, rpy);
    const int m = c.model.m;
    Kinematics k;
    k.lengths.resize(m);
    k.unit.resize(m, 3);
    k.at.resize(6, m);
    for (int i = 0; i < m; i++) {
        k.lengths[i] = c.data.length[i];
        for (int j = 0; j < 3; j++) {
            k.unit(i, j) = c.data.u[i][j];
        }
        for (int row = 0; row < 6; row++) {
            k.at(row, i) = c.data.at[row][i];
        }
    }
    return k;
}

void check_positions(const Positions &p)
{
    for (size_t i = 0; i < p.shape(0); i++) {
        if (!std::isfinite(p(i, 0)) || !std::isfinite(p(i, 1)) || !std::isfinite(p(i, 2))) {
            throw InputError("positions: row " + std::to_string(i) +
                             ": expected finite coordinates [m]");
        }
    }
}

const OrientationSet &set_or_constant(const std::optional<OrientationSet> &set,
                                      OrientationSet &fallback)
{
    if (set) {
        if (set->items.empty()) {
            throw InputError("orientations: expected at least one orientation");
        }
        return *set;
    }
    fallback = OrientationSet::parse("constant");
    return fallback;
}

std::vector<Eigen::Matrix3d> rotations(const OrientationSet &s)
{
    std::vector<Eigen::Matrix3d> out;
    out.reserve(s.items.size());
    for (const auto &o : s.items) {
        out.push_back(o.R());
    }
    return out;
}

// One pose's result into the arrays of evaluate_many at index q (m cables).
inline void store(const PoseResult &res, size_t q, size_t m, bool *feas, bool *conv, int32_t *it,
                  double *mg, double *f)
{
    feas[q] = res.feasible;
    conv[q] = res.converged;
    it[q] = res.iterations;
    mg[q] = res.has_margin ? res.margin : k_nan;
    double *fq = f + q * m;
    if (res.forces.size() == static_cast<Eigen::Index>(m)) {
        std::memcpy(fq, res.forces.data(), m * sizeof(double));
    } else {
        std::fill(fq, fq + m, k_nan);
    }
}

Batch evaluate_many(const Robot &robot, const Positions &positions,
                    const std::optional<OrientationSet> &orientations, const std::string &method,
                    const std::optional<Vec6> &wrench, int threads, double dykstra_tol,
                    int dykstra_iter, bool margin_always)
{
    const Method meth = parse_method(method);
    const DykstraOptions dyk = dykstra_options(dykstra_tol, dykstra_iter);
    ExactOptions ex;
    ex.margin_always = margin_always;
    check_threads(threads);
    check_positions(positions);
    OrientationSet fallback;
    const auto Rs = rotations(set_or_constant(orientations, fallback));
    const Wrench w = wrench_or(robot, wrench);
    {
        PoseEvaluator probe(robot, meth, dyk, ex);
    } // options checked before any work
    const size_t n = positions.shape(0), k = Rs.size(), m = robot.cables.size();
    Out<bool> feasible({n, k}), converged({n, k});
    Out<double> forces({n, k, m}), margin({n, k});
    Out<int32_t> iterations({n, k});
    bool *feas = feasible.data(), *conv = converged.data();
    double *f = forces.data(), *mg = margin.data();
    int32_t *it = iterations.data();
    const double *p = positions.data();
    parallel_for(n * k, threads, [&](size_t begin, size_t end) {
        PoseEvaluator ev(robot, meth, dyk, ex);
        for (size_t q = begin; q < end; q++) {
            const size_t i = q / k;
            const Eigen::Vector3d r(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
            store(ev.evaluate(r, Rs[q % k], w), q, m, feas, conv, it, mg, f);
        }
    });
    return Batch{feasible.release(), forces.release(), margin.release(), iterations.release(),
                 converged.release()};
}

double thread_cpu_s()
{
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The same loop as evaluate_many (single thread, no numpy, no argument conversion), timed
// inside C++: the library's own time per call, for the overhead benchmark (python/bench).
// Returns (wall, CPU time of this thread) [s].
std::pair<double, double> reference_loop(const Robot &robot, const Positions &positions,
                                         const OrientationSet &orientations,
                                         const std::string &method)
{
    const Method meth = parse_method(method);
    const auto Rs = rotations(orientations);
    const Wrench w = robot.wrench;
    const size_t n = positions.shape(0), k = Rs.size(), m = robot.cables.size();
    const double *p = positions.data();
    nb::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_s();
    std::unique_ptr<bool[]> feas(new bool[n * k]()), conv(new bool[n * k]());
    std::vector<double> f(n * k * m), mg(n * k);
    std::vector<int32_t> it(n * k);
    PoseEvaluator ev(robot, meth);
    for (size_t q = 0; q < n * k; q++) {
        const size_t i = q / k;
        const Eigen::Vector3d r(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
        store(ev.evaluate(r, Rs[q % k], w), q, m, feas.get(), conv.get(), it.data(), mg.data(),
              f.data());
    }
    const double c1 = thread_cpu_s();
    const auto t1 = std::chrono::steady_clock::now();
    return {std::chrono::duration<double>(t1 - t0).count(), c1 - c0};
}

const char k_units[] = " r: platform position [m]; rpy: roll, pitch, yaw [rad]; wrench: "
                       "(fx, fy, fz, mx, my, mz) [N, N m], None = the robot's.";

} // namespace

void bind_pose(nb::module_ &m)
{
    nb::class_<Kinematics>(m, "Kinematics", "Inverse kinematics at one pose.")
        .def_ro("lengths", &Kinematics::lengths, "(m,) cable lengths |l_i| [m].")
        .def_ro("unit", &Kinematics::unit,
                "(m, 3) unit vectors u_i, platform anchor to base "
                "anchor, world frame.")
        .def_ro("structure_matrix", &Kinematics::at,
                "(6, m) structure matrix A^T: column i is [u_i; (R b_i) x u_i].");
    nb::class_<PoseResult>(m, "PoseResult", "A force distribution at one pose.")
        .def_ro("feasible", &PoseResult::feasible)
        .def_prop_ro(
            "forces",
            [](const PoseResult &r) -> std::optional<Eigen::VectorXd> {
                if (r.forces.size() == 0) {
                    return std::nullopt;
                }
                return r.forces;
            },
            "(m,) cable forces [N] of the distribution found, or None (no vector: infeasible, "
            "or exact proved feasibility without one).")
        .def_prop_ro(
            "margin",
            [](const PoseResult &r) -> std::optional<double> {
                return r.has_margin ? std::optional<double>(r.margin) : std::nullopt;
            },
            "exact: capacity margin [N or N m] when computed, else None.")
        .def_ro("iterations", &PoseResult::iterations, "dykstra: iterations used.")
        .def_ro("converged", &PoseResult::converged, "dykstra: converged within the cap.");
    nb::class_<Check>(m, "Check", "Result of verify().")
        .def_ro("ok", &Check::ok, "every force within its bounds and the residual within tol.")
        .def_ro("residual", &Check::residual, "max_k |(A^T f + w)_k| [N or N m].")
        .def_ro("worst_excess", &Check::worst_excess,
                "largest distance of a force outside its bounds [N], 0 if none.")
        .def_ro("worst_cable", &Check::worst_cable,
                "cable of worst_excess (0-based), -1 if "
                "none.");
    nb::class_<Batch>(m, "Batch", "Force distributions at N positions x K orientations.")
        .def_ro("feasible", &Batch::feasible, nb::rv_policy::reference, "(N, K) bool.")
        .def_ro("forces", &Batch::forces, nb::rv_policy::reference,
                "(N, K, m) cable forces [N]; NaN where no vector.")
        .def_ro("margin", &Batch::margin, nb::rv_policy::reference,
                "(N, K) exact: capacity margin [N or N m]; NaN where "
                "not computed.")
        .def_ro("iterations", &Batch::iterations, nb::rv_policy::reference,
                "(N, K) dykstra iterations.")
        .def_ro("converged", &Batch::converged, nb::rv_policy::reference,
                "(N, K) dykstra converged.");

    m.def("kinematics", &kinematics, nb::arg("robot"), nb::arg("r"), nb::arg("rpy") = Vec3{0, 0, 0},
          (std::string("Inverse kinematics and structure matrix at a pose; InputError when a "
                       "cable has zero length or the pose is not finite.") +
           k_units)
              .c_str());
    m.def(
        "structure_matrix",
        [](const Robot &robot, const Vec3 &r, const Vec3 &rpy) {
            return kinematics(robot, r, rpy).at;
        },
        nb::arg("robot"), nb::arg("r"), nb::arg("rpy") = Vec3{0, 0, 0},
        (std::string("(6, m) structure matrix A^T at a pose.") + k_units).c_str());
    m.def(
        "forces",
        [](const Robot &robot, const Vec3 &r, const Vec3 &rpy, const std::string &method,
           const std::optional<Vec6> &wrench, double dykstra_tol, int dykstra_iter,
           bool margin_always) {
            ExactOptions ex;
            ex.margin_always = margin_always;
            PoseEvaluator ev(robot, parse_method(method),
                             dykstra_options(dykstra_tol, dykstra_iter), ex);
            return ev.evaluate(vec(r), rotation(rpy), wrench_or(robot, wrench));
        },
        nb::arg("robot"), nb::arg("r"), nb::arg("rpy") = Vec3{0, 0, 0}, nb::arg("method") = "icf",
        nb::arg("wrench") = nb::none(), nb::arg("dykstra_tol") = 1e-6,
        nb::arg("dykstra_iter") = 5000, nb::arg("margin_always") = false,
        (std::string(
             "Force distribution at a pose by `method` (one of METHODS: cf, icf, "
             "dykstra, exact, nearest), as `endless forces`. dykstra_tol [N], dykstra_iter: "
             "Dykstra's stop rule; margin_always: exact computes the capacity margin "
             "also when ICF succeeds.") +
         k_units)
            .c_str());
    m.def(
        "verify",
        [](const Robot &robot, const Vec3 &r, const Vec3 &rpy, const std::vector<double> &f,
           const std::optional<Vec6> &wrench, double tol) {
            Core c(robot);
            if (f.size() != c.model.m) {
                throw InputError("f: expected " + std::to_string(c.model.m) +
                                 " forces [N], found " + std::to_string(f.size()));
            }
            c.ik(r, rpy);
            const Wrench w = wrench_or(robot, wrench);
            endless_fd_check_f64_t chk{};
            const endless_status_t st =
                endless_fd_verify_f64(&c.model, &c.data, w.data(), f.data(), tol, &chk);
            if (st != ENDLESS_OK && st != ENDLESS_E_INFEASIBLE) {
                throw InputError(std::string("verify: ") + endless_status_str(st));
            }
            return Check{st == ENDLESS_OK, chk.residual, chk.worst_excess, chk.worst_cable};
        },
        nb::arg("robot"), nb::arg("r"), nb::arg("rpy"), nb::arg("f"),
        nb::arg("wrench") = nb::none(), nb::arg("tol") = 1e-6,
        (std::string("Check forces f (m,) [N] at a pose: bounds exactly, |A^T f + w|_inf <= tol "
                     "[N or N m] (the C core's endless_fd_verify_f64).") +
         k_units)
            .c_str());
    m.def(
        "capacity_margin",
        [](const Robot &robot, const Vec3 &r, const Vec3 &rpy, const std::optional<Vec6> &wrench) {
            return capacity_margin(robot, vec(r), rotation(rpy), wrench_or(robot, wrench));
        },
        nb::arg("robot"), nb::arg("r"), nb::arg("rpy") = Vec3{0, 0, 0},
        nb::arg("wrench") = nb::none(),
        (std::string("Capacity margin [N or N m] by hyperplane shifting: > 0 strictly feasible, "
                     "< 0 infeasible; NaN when the inverse kinematics fails.") +
         k_units)
            .c_str());

    m.def("evaluate_many", &evaluate_many, nb::arg("robot"), nb::arg("positions"),
          nb::arg("orientations") = nb::none(), nb::arg("method") = "icf",
          nb::arg("wrench") = nb::none(), nb::arg("threads") = 1, nb::arg("dykstra_tol") = 1e-6,
          nb::arg("dykstra_iter") = 5000, nb::arg("margin_always") = false,
          "forces() at every position (N, 3) [m] (float64, C order) x every orientation of the "
          "set (None: identity only), on `threads` threads with the GIL released. Each result "
          "equals the scalar call's.");
    m.def(
        "margin_many",
        [](const Robot &robot, const Positions &positions,
           const std::optional<OrientationSet> &orientations, const std::optional<Vec6> &wrench,
           int threads) {
            check_threads(threads);
            check_positions(positions);
            OrientationSet fallback;
            const auto Rs = rotations(set_or_constant(orientations, fallback));
            const Wrench w = wrench_or(robot, wrench);
            const size_t n = positions.shape(0), k = Rs.size();
            Out<double> out({n, k});
            double *o = out.data();
            const double *p = positions.data();
            parallel_for(n * k, threads, [&](size_t begin, size_t end) {
                PoseEvaluator ev(robot, Method::exact);
                for (size_t q = begin; q < end; q++) {
                    const size_t i = q / k;
                    o[q] = ev.capacity_margin(Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]),
                                              Rs[q % k], w);
                }
            });
            return out.release();
        },
        nb::arg("robot"), nb::arg("positions"), nb::arg("orientations") = nb::none(),
        nb::arg("wrench") = nb::none(), nb::arg("threads") = 1,
        "(N, K) capacity_margin() at positions (N, 3) [m] x orientations [N or N m], GIL "
        "released.");
    m.def(
        "lengths_many",
        [](const Robot &robot, const Positions &positions,
           const std::optional<OrientationSet> &orientations, int threads) {
            check_threads(threads);
            check_positions(positions);
            OrientationSet fallback;
            const OrientationSet &set = set_or_constant(orientations, fallback);
            const size_t n = positions.shape(0), k = set.items.size(), mc = robot.cables.size();
            Core proto(robot);
            Out<double> out({n, k, mc});
            double *o = out.data();
            const double *p = positions.data();
            parallel_for(n * k, threads, [&](size_t begin, size_t end) {
                Core c = proto;
                for (size_t q = begin; q < end; q++) {
                    const size_t i = q / k;
                    const Orientation &ori = set.items[q % k];
                    try {
                        c.ik({p[3 * i], p[3 * i + 1], p[3 * i + 2]},
                             {ori.roll, ori.pitch, ori.yaw});
                        std::copy(c.data.length, c.data.length + mc, o + q * mc);
                    } catch (const InputError &) {
                        std::fill(o + q * mc, o + (q + 1) * mc, k_nan);
                    }
                }
            });
            return out.release();
        },
        nb::arg("robot"), nb::arg("positions"), nb::arg("orientations") = nb::none(),
        nb::arg("threads") = 1,
        "(N, K, m) cable lengths [m] at positions (N, 3) [m] x orientations; NaN where the "
        "inverse kinematics fails.");
    m.def(
        "in_workspace",
        [](const Robot &robot, const Positions &positions, const OrientationSet &orientations,
           const std::string &method, const std::string &criterion,
           const std::optional<Vec6> &wrench, int threads, double dykstra_tol, int dykstra_iter) {
            WorkspaceSpec spec;
            spec.method = parse_method(method);
            spec.criterion = parse_criterion(criterion);
            spec.orientations = orientations;
            spec.dykstra = dykstra_options(dykstra_tol, dykstra_iter);
            spec.wrenches = WrenchSet::single(wrench_or(robot, wrench));
            check_threads(threads);
            check_positions(positions);
            {
                PoseEvaluator probe(robot, spec.method, spec.dykstra);
            }
            const size_t n = positions.shape(0);
            Out<bool> out({n});
            bool *o = out.data();
            const double *p = positions.data();
            parallel_for(n, threads, [&](size_t begin, size_t end) {
                PoseEvaluator ev(robot, spec.method, spec.dykstra);
                for (size_t i = begin; i < end; i++) {
                    o[i] = position_in_workspace(
                        ev, Eigen::Vector3d(p[3 * i], p[3 * i + 1], p[3 * i + 2]), spec);
                }
            });
            return out.release();
        },
        nb::arg("robot"), nb::arg("positions"), nb::arg("orientations"), nb::arg("method") = "icf",
        nb::arg("criterion") = "total", nb::arg("wrench") = nb::none(), nb::arg("threads") = 1,
        nb::arg("dykstra_tol") = 1e-6, nb::arg("dykstra_iter") = 5000,
        "(N,) bool: is each position (N, 3) [m] in the workspace (criterion 'total': every "
        "orientation feasible; 'inclusion': at least one)?");
    m.def("_reference_loop", &reference_loop, nb::arg("robot"), nb::arg("positions"),
          nb::arg("orientations"), nb::arg("method") = "icf",
          "Benchmark only: evaluate_many's loop in C++ alone (one thread, results in C++ "
          "vectors), its wall time and the thread's CPU time [s], measured inside C++.");
}

} // namespace endless::py
