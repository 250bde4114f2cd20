// Robot images (docs/robot-image.md): checked wrappers of the C writer and parser
// (endless/image.h) for `endless pack`, `endless inspect` and the host tools. Host only.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "endless/host/certify.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/image.h"

namespace endless
{

// The image's description of an orientation set (constant, rpy:, yaw:N as a full turn,
// range:). Throws InputError when a count exceeds 65535 or the set cannot be described (the
// expansion by endless_image_orientation_at must give set.items exactly).
endless_image_orientation_t image_orientation(const OrientationSet &set);

// The maps of an image over robot.frame with cells of `cell` metres: 1 byte per cell, x
// fastest, as WorkspaceResult::grid. workspace: 1 = in the total-orientation workspace;
// free: 1 = free of interference.
struct ImageMaps {
    double cell = 0.05;
    Eigen::Vector3i dims = Eigen::Vector3i::Zero();
    std::vector<unsigned char> workspace;
    std::vector<unsigned char> free;
    std::vector<unsigned char> certified; // empty: none (section 10); 1 = certified inside
};

// What the format cannot hold: a name over 31 characters, more than ENDLESS_IMAGE_MAX_BUSES
// buses, a bus name over 15 characters (InputError naming it).
void check_image_limits(const Robot &robot);

// Serialise an image with endless_image_write. Throws InputError for what the format cannot
// hold (a name over 31 characters, more than ENDLESS_IMAGE_MAX_BUSES buses, a bus name over 15
// characters, map dimensions that are not the frame's grid) and when the C parser refuses the
// result ("robot image refused by the parser: REASON: FIELD").
std::string encode_image(const Robot &robot, const OrientationSet &set, const ImageMaps &maps);

struct PackSpec {
    OrientationSet orientations;
    double cell = 0.05;              // [m]
    double anchor_zone_m = 0.1;      // interference: see InterferenceSpec
    Method method = Method::nearest; // force distribution of the workspace map
    int threads = 1;
    bool progress = false;
    bool certify = false;       // also the certified map (certify_workspace, section 10)
    int certify_depth = 2;      // CertifySpec::max_depth
    long certify_evals = 20000; // CertifySpec::max_evaluations
    Box certify_box;            // CertifySpec::only (default: every cell)
};

struct PackResult {
    std::string image;
    ImageMaps maps;
    long workspace_cells = 0, free_cells = 0, both_cells = 0;
    double workspace_seconds = 0, interference_seconds = 0;
    CertifiedMap certified; // with PackSpec::certify: the three-valued map
};

// The maps as the firmware needs them: grid_workspace with spec.method (nearest by default:
// exact up to the border; criterion total,
// the robot's wrench, early exit) and numeric_interference_map with CellRule::cell (a cell
// is free when no pair comes closer than the cable diameter anywhere in it, for the set's
// orientations and the arcs between them); with spec.certify also certify_workspace (the yaw
// interval of the set, the robot's wrench), whose inside cells become the certified map; then
// encode_image. Throws as those do.
PackResult pack_image(const Robot &robot, const PackSpec &spec);

// A C source that defines `const uint8_t SYMBOL[N]` holding the image and
// `const size_t SYMBOL_size`, for MCU builds that link the image into flash. Throws
// InputError for a symbol that is not a C identifier.
std::string image_c_array(const std::string &image, const std::string &symbol,
                          const std::string &comment);

// endless_image_parse on bytes; throws InputError("SOURCE: REASON: FIELD (byte OFFSET)").
// The view points into `bytes`, which must outlive it.
endless_image_t parse_image(const std::string &bytes, const std::string &source);

// The Robot an image holds (for round trips and `endless inspect`).
Robot image_robot(const endless_image_t &img);

} // namespace endless
