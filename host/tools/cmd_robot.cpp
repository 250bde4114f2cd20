#include "cli.hpp"
#include "endless/host/error.hpp"

namespace endless::cli {

int cmd_robot(const std::vector<std::string> &argv)
{
    (void)argv;
    throw Error("not built yet");
}

} // namespace endless::cli
