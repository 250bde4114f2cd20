// Design families and the design objective (host/lib/src/design.cpp, docs/design.md).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "check.hpp"
#include "endless/host/design.hpp"
#include "endless/host/error.hpp"
#include "endless/host/workspace.hpp"

using namespace endless;

namespace
{

// The objective's workspace is the exact method's grid workspace of the same grid and turn.
void test_matches_workspace()
{
    for (const Robot &r : {make_z9(ZParams{}), make_z12(ZParams{})}) {
        DesignSettings s;
        s.cell = 0.25;
        s.yaw = 12;
        s.critical_yaw = false;
        const DesignScore d = evaluate_design(r, s);
        s.critical_yaw = true;
        const DesignScore c = evaluate_design(r, s);
        CHECK(c.workspace_cells <= d.workspace_cells); // more yaws, never more cells
        WorkspaceSpec ws;
        ws.method = Method::exact;
        ws.orientations = OrientationSet::parse("yaw:12");
        GridSpec g;
        g.cell = 0.25;
        const WorkspaceResult w = grid_workspace(r, ws, g);
        CHECK_MSG(d.workspace_cells == w.feasible_points,
                  r.name + ": " + std::to_string(d.workspace_cells) + " cells against " +
                      std::to_string(w.feasible_points));
        CHECK(d.cells == static_cast<long>(w.grid.size()));
        CHECK(d.workspace_cells > 0); // Z9 and Z12 are endless: sanity of the objective
        CHECK(d.best_margin > 0);
        CHECK(std::abs(d.free_m3 + d.overlap_m3 - d.workspace_m3) < 1e-12);
    }
    // Z9 of Table 1 (h_P = 0.3) meets its middle cables inside its workspace
    // (docs/interference.md); with h_P = 0.2 it does not.
    DesignSettings s;
    s.cell = 0.1;
    s.yaw = 36;
    ZParams p;
    const DesignScore a = evaluate_design(make_z9(p), s);
    p.hP = 0.2;
    const DesignScore b = evaluate_design(make_z9(p), s);
    CHECK(a.overlap_cells > 0);
    CHECK(b.overlap_cells == 0 && b.workspace_cells > 0);
}

// Z12 is the family L444-sym at phase 0 with the paper's heights: the same robot up to the
// order of the anchors, the same score.
void test_family_contains_z12()
{
    const DesignFamily f = parse_family("L444-sym");
    const Robot r = design_robot(f, {2.0, 0.3, 0.5, 0.6, 0.0, 0.0, 0.0});
    const Robot z = make_z12(ZParams{});
    CHECK(r.cables.size() == 12);
    for (const auto &c : r.cables) {
        bool found = false;
        for (const auto &d : z.cables) {
            found = found ||
                    ((c.base - d.base).norm() < 1e-12 && (c.platform - d.platform).norm() < 1e-12);
        }
        CHECK(found);
    }
    DesignSettings s;
    s.cell = 0.25;
    s.yaw = 12;
    s.critical_yaw = false; // the order of the anchors changes the critical yaws' order only
    CHECK(evaluate_design(r, s).workspace_cells == evaluate_design(z, s).workspace_cells);
}

// A two-cable layer fails at its critical yaw (docs/design.md): this L332 design found by the
// first search at 24 samples has 0.72 m^3 there, none at 360 samples or with the critical yaws.
void test_critical_yaw()
{
    const Robot r = design_robot(parse_family("L332-sym"), {1.62376, 0.0506763, 0.713174, 0.13731,
                                                            0.0747499, 0.945478, 1.87663});
    const std::vector<double> crit = critical_yaws(r);
    CHECK(crit.size() == 2 * (3 + 3 + 1)); // pairs of each layer, two yaws each
    for (double phi : crit) {
        CHECK(phi > -M_PI - 1e-12 && phi <= M_PI + 1e-12);
    }
    DesignSettings s;
    s.cell = 0.2;
    s.yaw = 24;
    s.interference = false;
    s.critical_yaw = false;
    CHECK(evaluate_design(r, s).workspace_cells == 90);
    s.yaw = 360;
    CHECK(evaluate_design(r, s).workspace_cells == 0);
    s.yaw = 24;
    s.critical_yaw = true;
    const DesignScore c = evaluate_design(r, s);
    CHECK(c.workspace_cells == 0 && c.best_margin < 0);
    CHECK(critical_yaws(make_z9(ZParams{})).size() == 2 * 3 * 3);
}

// Obviously bad designs score nothing: every top cable from one corner (no yaw torque of
// both signs), and a layer whose cables all leave one face.
void test_bad_designs()
{
    const DesignFamily f = parse_family("L332-asym");
    DesignSettings s;
    s.cell = 0.25;
    s.yaw = 12;
    const DesignScore one_corner = evaluate_design(
        design_robot(f, {2.0, 0.3, 0.5, 0.5, 0.0, 0.01, 0.02, 0, 1.3, 2.6, 1, 3}), s);
    CHECK(one_corner.workspace_cells == 0);
    CHECK(one_corner.best_margin < 0);
    const DesignScore one_face = evaluate_design(
        design_robot(f, {2.0, 0.3, 0.5, 0.5, 0.0, 1.3, 2.6, 0.1, 0.5, 0.9, 1, 3}), s);
    CHECK(one_face.workspace_cells == 0);
}

void test_families_and_input()
{
    for (const auto &n : design_family_names()) {
        const DesignFamily f = parse_family(n);
        CHECK(f.cables() == 7 || f.cables() == 8);
        CHECK(f.names().size() == f.lower().size() && f.names().size() == f.upper().size());
        std::vector<double> mid;
        for (size_t k = 0; k < f.lower().size(); k++) {
            // asym: distinct anchors (0.37 m apart along the perimeter)
            mid.push_back(f.symmetric || k < 4 ? (f.lower()[k] + f.upper()[k]) / 2
                                               : std::fmod(0.37 * static_cast<double>(k), 4.0));
        }
        const Robot r = design_robot(f, mid, 1, 10, 0.5);
        CHECK(static_cast<int>(r.cables.size()) == f.cables());
        CHECK(std::abs(r.wrench[2] + 9.81 * 0.5) < 1e-12);
    }
    CHECK(parse_family("L332-asym").names().size() == 12);
    CHECK(parse_family("L322-sym").names().size() == 7);
    CHECK_THROWS(InputError, parse_family("L532-sym"), "family: expected L<top><middle><bottom>");
    CHECK_THROWS(InputError, parse_family("L332-foo"), "found 'L332-foo'");
    CHECK_THROWS(InputError, parse_family("L111-sym"), "6 to 12 in all");
    const DesignFamily f = parse_family("L322-sym");
    CHECK_THROWS(InputError, design_robot(f, {1, 2, 3}),
                 "L322-sym: expected 7 parameters, found 3");
    CHECK_THROWS(InputError, design_robot(f, {2.0, 0.7, 0.5, 0.5, 0, 0, 0}),
                 "parameter rP = 0.7: expected 0.05 .. 0.6");
    CHECK_THROWS(InputError, design_robot(f, {2.0, NAN, 0.5, 0.5, 0, 0, 0}), "parameter rP");
    DesignSettings s;
    s.cell = 0;
    CHECK_THROWS(InputError, evaluate_design(make_z9(ZParams{}), s), "design cell");
}

// The CLI: families, robot, evaluate (the numbers of the library), one-line errors.
void test_cli()
{
    const std::string dir = endless::test::temp_dir("design");
    const std::string cli = ENDLESS_CLI;
    const std::string robot = dir + "/d.json";
    CHECK(std::system((cli + " design robot L322-sym 2,0.3,0.5,0.5,0,0,0 -o " + robot).c_str()) ==
          0);
    const Robot r = load_robot(robot);
    CHECK(r.cables.size() == 7);
    CHECK(
        std::system((cli + " design evaluate " + robot + " --cell 0.5 --yaw 6 > " + dir + "/e.json")
                        .c_str()) == 0);
    const std::string e = endless::test::slurp(dir + "/e.json");
    DesignSettings s;
    s.cell = 0.5;
    s.yaw = 6;
    const DesignScore d = evaluate_design(r, s);
    CHECK_MSG(
        e.find("\"workspace_cells\":" + std::to_string(d.workspace_cells)) != std::string::npos, e);
    CHECK(std::system((cli + " design robot L322-sym 2,0.9,0.5,0.5,0,0,0 -o " + dir +
                       "/bad.json 2> " + dir + "/err.txt")
                          .c_str()) != 0);
    CHECK(endless::test::slurp(dir + "/err.txt") ==
          "endless design: L322-sym: parameter rP = 0.9: expected 0.05 .. 0.6\n");
    CHECK(!std::ifstream(dir + "/bad.json"));
    // --reproduce on the shipped robots, coarse: one row per robot file, the library's volume
    CHECK(std::system((cli + " design --reproduce --cell 0.5 --yaw 6 --robots " +
                       std::string(ENDLESS_SOURCE_DIR) + "/robots -o " + dir + "/table.md")
                          .c_str()) == 0);
    const std::string table = endless::test::slurp(dir + "/table.md");
    CHECK_MSG(table.find("| z9 | 9 | ") != std::string::npos, table);
    CHECK(table.find("| z12 | 12 | ") != std::string::npos);
    DesignSettings z;
    z.cell = 0.5;
    z.yaw = 6;
    Robot z12 = load_robot(std::string(ENDLESS_SOURCE_DIR) + "/robots/z12.json");
    char vol[32];
    std::snprintf(vol, sizeof vol, "%.3f", evaluate_design(z12, z).workspace_m3);
    CHECK_MSG(table.find(std::string("| z12 | 12 | ") + vol + " |") != std::string::npos, table);
}

} // namespace

int main()
{
    endless::test::run("matches workspace", test_matches_workspace);
    endless::test::run("family contains z12", test_family_contains_z12);
    endless::test::run("bad designs", test_bad_designs);
    endless::test::run("critical yaw", test_critical_yaw);
    endless::test::run("families and input", test_families_and_input);
    endless::test::run("cli", test_cli);
    return endless::test::finish();
}
