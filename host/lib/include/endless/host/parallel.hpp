// Parallel work with progress for the host's long runs (workspace grids and hulls,
// interference maps, pack). Host only.
#pragma once

#include <functional>

namespace endless
{

// Runs work(worker, unit) for every unit in [0, units) on `threads` workers (worker in
// [0, threads)), units taken in order from a shared counter. With `progress` the calling
// thread reports on stderr: on a terminal a bar with the percentage and the estimated time
// left, otherwise one line "LABEL: P% (DONE/UNITS), T left" at most every 10 s (docs/output.md).
// The first exception of a worker stops the others and is rethrown here.
void parallel_for(int threads, bool progress, const char *label, long units,
                  const std::function<void(int worker, long unit)> &work);

} // namespace endless
