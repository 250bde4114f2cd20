// Robots (load, save, the generators, anchors and limits as arrays) and orientation sets.
#include <cmath>
#include <sstream>

#include "common.hpp"
#include "endless/model.h"

namespace endless::py
{

namespace
{

std::string fmt(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

// The generator options are checked as `endless robot` checks them, with the same messages
// (the option named as the keyword argument).
double length(const char *name, double v)
{
    if (!(v > 0 && v <= ENDLESS_MODEL_MAX_COORD_M)) {
        throw InputError(std::string(name) + ": expected a length in (0, " +
                         std::to_string(ENDLESS_MODEL_MAX_COORD_M) + "] m, found " + fmt(v));
    }
    return v;
}

void check_below(const char *low, double lo, const char *high, double hi)
{
    if (!(lo < hi)) {
        throw InputError(std::string(low) + ": expected a height below " + high + " = " + fmt(hi) +
                         " m, found " + fmt(lo));
    }
}

void check_forces(double f_min, double f_max)
{
    if (!(f_min >= 0)) {
        throw InputError("f_min: expected a force >= 0 N, found " + fmt(f_min));
    }
    if (!(f_max >= f_min + 1e-3 && f_max <= ENDLESS_MODEL_MAX_FORCE_N)) {
        throw InputError("f_max: expected a force in [fmin + 0.001, " +
                         std::to_string(ENDLESS_MODEL_MAX_FORCE_N) +
                         "] N with fmin = " + fmt(f_min) + ", found " + fmt(f_max));
    }
}

Robot z_family(bool z12, double rB, double rP, double HB, double hB, double HP, double hP,
               double f_min, double f_max, const std::optional<std::string> &name)
{
    check_forces(f_min, f_max);
    ZParams p;
    p.rB = length("rB", rB);
    p.rP = length("rP", rP);
    p.HB = length("HB", HB);
    p.hB = length("hB", hB);
    p.HP = length("HP", HP);
    p.hP = length("hP", hP);
    check_below("hB", p.hB, "HB", p.HB);
    check_below("hP", p.hP, "HP", p.HP);
    p.f_min = f_min;
    p.f_max = f_max;
    Robot r = z12 ? make_z12(p) : make_z9(p);
    if (name) {
        if (name->empty()) {
            throw InputError("name: expected a non-empty name");
        }
        r.name = *name;
    }
    return r;
}

RowsX3 anchors(const Robot &r, bool base)
{
    RowsX3 a(static_cast<Eigen::Index>(r.cables.size()), 3);
    for (size_t i = 0; i < r.cables.size(); i++) {
        a.row(static_cast<Eigen::Index>(i)) =
            (base ? r.cables[i].base : r.cables[i].platform).transpose();
    }
    return a;
}

Eigen::VectorXd limits(const Robot &r, bool lo)
{
    Eigen::VectorXd v(static_cast<Eigen::Index>(r.cables.size()));
    for (size_t i = 0; i < r.cables.size(); i++) {
        v[static_cast<Eigen::Index>(i)] = lo ? r.cables[i].f_min : r.cables[i].f_max;
    }
    return v;
}

const char k_z_doc[] =
    "The paper's Table 1 family: base radius rB, platform radius rP, base layers HB > hB, "
    "platform layers HP > hP [m]; every cable's force limits f_min, f_max [N]. Winches on "
    "ceil(m / 4) buses. Raises InputError as `endless robot` does.";

} // namespace

void bind_robot(nb::module_ &m)
{
    nb::class_<Robot>(m, "Robot",
                      "A robot description (robots/*.json, docs/robot-format.md). Arrays are "
                      "copies: change a robot with its methods and setters.")
        .def_static("load", &load_robot, nb::arg("path"),
                    "Load and validate a robot file; InputError('PATH: JSON.PATH: expected ..., "
                    "found ...') as the CLI.")
        .def_static("from_json", &parse_robot, nb::arg("text"), nb::arg("source") = "<string>",
                    "Parse a robot from JSON text; `source` names it in messages.")
        .def_static(
            "z9",
            [](double rB, double rP, double HB, double hB, double HP, double hP, double f_min,
               double f_max, std::optional<std::string> name) {
                return z_family(false, rB, rP, HB, hB, HP, hP, f_min, f_max, name);
            },
            nb::arg("rB") = 2.0, nb::arg("rP") = 0.3, nb::arg("HB") = 3.0, nb::arg("hB") = 2.0,
            nb::arg("HP") = 0.5, nb::arg("hP") = 0.3, nb::arg("f_min") = 1.0,
            nb::arg("f_max") = 10.0, nb::arg("name") = nb::none(),
            (std::string("Endless Z9 (9 cables). ") + k_z_doc).c_str())
        .def_static(
            "z12",
            [](double rB, double rP, double HB, double hB, double HP, double hP, double f_min,
               double f_max, std::optional<std::string> name) {
                return z_family(true, rB, rP, HB, hB, HP, hP, f_min, f_max, name);
            },
            nb::arg("rB") = 2.0, nb::arg("rP") = 0.3, nb::arg("HB") = 3.0, nb::arg("hB") = 2.0,
            nb::arg("HP") = 0.5, nb::arg("hP") = 0.3, nb::arg("f_min") = 1.0,
            nb::arg("f_max") = 10.0, nb::arg("name") = nb::none(),
            (std::string("Endless Z12 (12 cables). ") + k_z_doc).c_str())
        .def_static(
            "cube8",
            [](double f_min, double f_max, std::optional<std::string> name) {
                check_forces(f_min, f_max);
                Robot r = make_cube8(f_min, f_max);
                if (name) {
                    if (name->empty()) {
                        throw InputError("name: expected a non-empty name");
                    }
                    r.name = *name;
                }
                return r;
            },
            nb::arg("f_min") = 1.0, nb::arg("f_max") = 10.0, nb::arg("name") = nb::none(),
            "A classic 8-cable robot of crossed type (4 x 4 x 3 m frame, 0.2 m platform cube); "
            "force limits [N].")
        .def("to_json", &robot_to_json,
             "The robot file's JSON text (round-trips through "
             "from_json).")
        .def("save", &save_robot, nb::arg("path"),
             "Write the robot file atomically (temporary file, then rename); Error on I/O "
             "failure.")
        .def(
            "with_force_limits",
            [](const Robot &r, double f_min, double f_max) {
                Robot c = r;
                c.set_force_limits(f_min, f_max);
                (void)c.model(); // the core's validation, as --fmin/--fmax of the CLI
                return c;
            },
            nb::arg("f_min"), nb::arg("f_max"),
            "A copy with every cable's limits set to [f_min, f_max] N, validated by the core "
            "(the CLI's --fmin/--fmax).")
        .def_rw("name", &Robot::name)
        .def_prop_ro(
            "m", [](const Robot &r) { return r.cables.size(); }, "Number of cables.")
        .def_prop_ro(
            "base", [](const Robot &r) { return anchors(r, true); },
            "(m, 3) base anchors a_i, world frame [m].")
        .def_prop_ro(
            "platform", [](const Robot &r) { return anchors(r, false); },
            "(m, 3) platform anchors b_i, platform frame [m].")
        .def_prop_ro(
            "f_min", [](const Robot &r) { return limits(r, true); },
            "(m,) minimum cable forces [N].")
        .def_prop_ro(
            "f_max", [](const Robot &r) { return limits(r, false); },
            "(m,) maximum cable forces [N].")
        .def_prop_rw(
            "wrench", [](const Robot &r) { return Eigen::VectorXd(r.wrench); },
            [](Robot &r, const Vec6 &w) { r.wrench = wrench_or(r, w); },
            "(6,) applied wrench: force [N] and torque about the platform origin [N m], world "
            "frame.")
        .def_prop_ro(
            "frame", [](const Robot &r) { return box_rows(r.frame); },
            "(2, 3) frame box: min and max corner [m].")
        .def_rw("cable_diameter_m", &Robot::cable_diameter_m, "Cable diameter [m].")
        .def_rw("platform_mass_kg", &Robot::platform_mass_kg, "Platform mass [kg].")
        .def("__repr__", [](const Robot &r) {
            return "<endless.Robot '" + r.name + "', " + std::to_string(r.cables.size()) +
                   " cables>";
        });

    nb::class_<OrientationSet>(
        m, "OrientationSet",
        "A set of platform orientations (roll, pitch, yaw) [rad], R = Rz(yaw) Ry(pitch) "
        "Rx(roll).")
        .def(nb::new_([](const std::string &spec) { return OrientationSet::parse(spec); }),
             nb::arg("spec"),
             "From the CLI's --orientation spec: 'constant', 'rpy:R,P,Y', 'yaw:N' (N angles "
             "-pi + 2 pi k / N), 'range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N'. InputError with the "
             "CLI's message for a malformed spec.")
        .def_static(
            "from_angles",
            [](nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> rpy) {
                OrientationSet set;
                const size_t n = rpy.shape(0);
                if (n == 0) {
                    throw InputError("from_angles: expected at least one orientation");
                }
                for (size_t k = 0; k < n; k++) {
                    Orientation o{rpy(k, 0), rpy(k, 1), rpy(k, 2)};
                    if (!std::isfinite(o.roll) || !std::isfinite(o.pitch) ||
                        !std::isfinite(o.yaw)) {
                        throw InputError("from_angles: row " + std::to_string(k) +
                                         ": expected finite angles [rad]");
                    }
                    set.items.push_back(o);
                }
                set.spec = "angles:" + std::to_string(n);
                return set;
            },
            nb::arg("rpy"), "From an (n, 3) float64 array of roll, pitch, yaw [rad].")
        .def_ro("spec", &OrientationSet::spec,
                "The spec it was made from ('angles:N' for "
                "arrays).")
        .def_prop_ro(
            "angles",
            [](const OrientationSet &s) {
                RowsX3 a(static_cast<Eigen::Index>(s.items.size()), 3);
                for (size_t k = 0; k < s.items.size(); k++) {
                    a.row(static_cast<Eigen::Index>(k)) << s.items[k].roll, s.items[k].pitch,
                        s.items[k].yaw;
                }
                return a;
            },
            "(n, 3) roll, pitch, yaw [rad], in the set's order.")
        .def_prop_ro(
            "rotations",
            [](const OrientationSet &s) {
                Out<double> out({s.items.size(), 3, 3});
                for (size_t k = 0; k < s.items.size(); k++) {
                    const Eigen::Matrix3d R = s.items[k].R();
                    for (int i = 0; i < 3; i++) {
                        for (int j = 0; j < 3; j++) {
                            out.data()[9 * k + 3 * static_cast<size_t>(i) +
                                       static_cast<size_t>(j)] = R(i, j);
                        }
                    }
                }
                return out.release();
            },
            nb::rv_policy::reference, "(n, 3, 3) rotation matrices, platform to world.")
        .def("__len__", [](const OrientationSet &s) { return s.items.size(); })
        .def("__repr__", [](const OrientationSet &s) {
            return "<endless.OrientationSet '" + s.spec + "', " + std::to_string(s.items.size()) +
                   " orientations>";
        });
}

} // namespace endless::py
