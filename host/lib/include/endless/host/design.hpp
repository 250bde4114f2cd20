// Design synthesis (docs/design.md): parametrised endless-type families with m = 7 .. 12
// cables and the objective a search maximises: the interference-free total-orientation
// workspace of the full yaw turn and the best worst-case capacity margin.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "endless/host/robot.hpp"

namespace endless
{

// A family "L<t><m><b>-sym" or "L<t><m><b>-asym": three layers of cables as in Z9 / Z12. The
// t cables of the top layer run from base height 3 m to one platform point (rP, 0, HP), the m
// middle ones from height hB to (0, 0, hP), the b bottom ones from 0 m to (0, 0, 0): cables of
// one layer share their platform point, so only cables of different layers can meet. Base
// anchors lie on the vertical edges and faces of the 4 x 4 x 3 m frame [-2, 2]^2 x [0, 3]
// (Z12's), at a perimeter coordinate s in [0, 4): corner k at s = k ((2, 2), (-2, 2), (-2, -2),
// (2, -2)), straight between. sym: a layer of n anchors at s0 + 4 k / n (one phase s0 per
// layer); asym: every anchor's s free. t, m, b in 1 .. 4, t + m + b in 6 .. 12.
struct DesignFamily {
    std::string name;
    int layers[3] = {0, 0, 0}; // cables of the top, middle and bottom layer
    bool symmetric = true;
    int cables() const { return layers[0] + layers[1] + layers[2]; }
    // parameter names and bounds, in order: hB, rP, HP, hP/HP, then the phases (sym, one per
    // layer) or the anchors' s (asym, top layer first)
    std::vector<std::string> names() const;
    std::vector<double> lower() const, upper() const;
};

// Parses a family name; InputError("family: expected L<t><m><b>-sym|asym ..., found ...").
DesignFamily parse_family(const std::string &name);
// The families the search of docs/design.md covers (m = 7 and 8, each sym and asym).
std::vector<std::string> design_family_names();

// The robot of family parameters x (size names().size(), inside the bounds, else InputError
// naming the parameter); f in [f_min, f_max] for every cable, the platform mass and its
// gravity wrench (0, 0, -9.81 mass, 0, 0, 0) at the platform origin; frame = the 4 x 4 x 3 m box.
Robot design_robot(const DesignFamily &family, const std::vector<double> &x, double f_min = 1.0,
                   double f_max = 10.0, double mass_kg = 0.0);

struct DesignSettings {
    double cell = 0.2;          // grid cell [m], centres box.min + (i + 1/2) cell
    int yaw = 24;               // yaw:N, the full turn
    Box box;                    // all zero: the robot's frame
    double anchor_zone_m = 0.1; // interference map (docs/interference.md)
    // also test the critical yaws: for every two cables of one platform point, the two yaws
    // at which the off-axis platform point's radial direction is parallel to the line of
    // their base anchors (docs/design.md: a two-cable layer fails there, between any samples)
    bool critical_yaw = true;
    bool interference = true; // numeric centre-rule map over the whole turn (continuous in yaw)
};

struct DesignScore {
    long cells = 0;              // grid cells
    long workspace_cells = 0;    // capacity margin > 0 at every yaw sample (exact method)
    long interference_cells = 0; // centres where two cables come closer than the diameter
    long overlap_cells = 0;      // both
    double workspace_m3 = 0, free_m3 = 0, overlap_m3 = 0; // W, W \ I, W and I
    // max over the cells of the min over the yaw samples of the capacity margin [N]: > 0 iff
    // the workspace is not empty; its position
    double best_margin = 0;
    Eigen::Vector3d best_at = Eigen::Vector3d::Zero();
    long margins = 0; // capacity margins computed
    double cpu_seconds = 0;
};

// The critical yaws of critical_yaw, in (-pi, pi] (none when every platform anchor is on the
// z axis); the radial direction is that of the first off-axis platform anchor.
std::vector<double> critical_yaws(const Robot &robot);

// The objective: one thread, deterministic. The workspace cells are the cells whose centre
// has a positive capacity margin (the robot's wrench) at every yaw of yaw:N and the critical
// yaws (without those: the exact method's verdict, as `endless workspace --method exact
// --grid`, cell for cell); each cell's scan over the
// yaw angles stops once it is below both 0 and the best worst-case margin so far, which
// changes the cost, not the result. Throws InputError for bad settings.
DesignScore evaluate_design(const Robot &robot, const DesignSettings &settings);
// The score as one JSON object (the field names above, best_margin as best_margin_n, best_at
// as [x, y, z]): what `endless design evaluate` prints and endless.evaluate_design returns.
std::string design_score_json(const DesignScore &score);

} // namespace endless
