// Design synthesis: the families and the objective of docs/design.md.
#include <nanobind/stl/vector.h>

#include "common.hpp"
#include "endless/host/design.hpp"

namespace endless::py
{

void bind_design(nb::module_ &m)
{
    m.def("design_families", &design_family_names,
          "The family names the search of docs/design.md covers ('L332-sym', ...).");
    m.def(
        "design_parameters",
        [](const std::string &family) {
            const DesignFamily f = parse_family(family);
            return nb::make_tuple(f.names(), f.lower(), f.upper(), f.cables());
        },
        nb::arg("family"),
        "(names, lower, upper, cables) of a family 'L<t><m><b>-sym|asym'; InputError for a bad "
        "name.");
    m.def(
        "design_robot",
        [](const std::string &family, const std::vector<double> &x, double f_min, double f_max,
           double mass_kg) { return design_robot(parse_family(family), x, f_min, f_max, mass_kg); },
        nb::arg("family"), nb::arg("x"), nb::arg("f_min") = 1.0, nb::arg("f_max") = 10.0,
        nb::arg("mass_kg") = 0.0,
        "The Robot of family parameters x (inside the bounds of design_parameters, else "
        "InputError); gravity wrench of mass_kg at the platform origin.");
    m.def(
        "evaluate_design",
        [](const Robot &robot, double cell, int yaw, const std::optional<std::array<Vec3, 2>> &box,
           bool interference, double anchor_zone, bool critical_yaw) {
            DesignSettings s;
            s.cell = cell;
            s.yaw = yaw;
            s.box = box_of(box, "box");
            s.interference = interference;
            s.anchor_zone_m = anchor_zone;
            s.critical_yaw = critical_yaw;
            DesignScore r;
            {
                nb::gil_scoped_release release;
                r = evaluate_design(robot, s);
            }
            return nb::module_::import_("json").attr("loads")(design_score_json(r));
        },
        nb::arg("robot"), nb::arg("cell") = 0.2, nb::arg("yaw") = 24, nb::arg("box") = nb::none(),
        nb::arg("interference") = true, nb::arg("anchor_zone") = 0.1,
        nb::arg("critical_yaw") = true,
        "The design objective (the robot's wrench, exact method, yaw:N over the full turn and, "
        "with critical_yaw, the critical yaws of docs/design.md, "
        "grid over box or the robot's frame) as a dict: workspace_m3 (capacity margin > 0 at "
        "every yaw), free_m3 and overlap_m3 (against the conservative interference map of the "
        "whole turn), best_margin_n (max over cells of min over yaw), margins, cpu_seconds. "
        "Same numbers as `endless design evaluate`.");
}

} // namespace endless::py
