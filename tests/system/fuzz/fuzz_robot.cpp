// libFuzzer target of the robot JSON loader (host/lib/src/robot_json.cpp, what every command
// reads): any text is refused with one InputError line of bounded length, or gives a robot
// that serialises and loads back to the same text. Nothing else may escape (a raw
// nlohmann or std exception is a crash here). Built and run by scripts/fuzz --target robot.
#include <cstddef>
#include <cstdint>
#include <string>

#include "endless/host/error.hpp"
#include "endless/host/robot.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const std::string text(reinterpret_cast<const char *>(data), size);
    try {
        const endless::Robot r = endless::parse_robot(text, "fuzz");
        const std::string again = endless::robot_to_json(r);
        if (endless::robot_to_json(endless::parse_robot(again, "again")) != again) {
            __builtin_trap();
        }
    } catch (const endless::InputError &e) {
        const std::string m = e.what();
        if (m.empty() || m.find('\n') != std::string::npos || m.size() > 1000) {
            __builtin_trap();
        }
    }
    return 0;
}
