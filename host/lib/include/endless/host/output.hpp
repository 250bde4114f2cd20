// Files the host tools write, each through the output layer (outfile.hpp); every writer
// throws Error naming the path on failure.
#pragma once

#include <string>
#include <vector>

#include "endless/host/outfile.hpp"
#include "endless/host/workspace.hpp"

namespace endless
{

void write_stl(const std::string &path, const Mesh &mesh, const std::string &name); // binary STL
void write_ply(const std::string &path, const Mesh &mesh);                          // ASCII PLY
void write_points_csv(const std::string &path, const std::vector<Eigen::Vector3d> &points);
// JSON report of a workspace run (volume_m3, bbox, counts, timings, settings)
std::string workspace_report_json(const Robot &robot, const WorkspaceSpec &spec,
                                  const WorkspaceResult &result);

} // namespace endless
