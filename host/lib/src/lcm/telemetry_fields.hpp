// The CSV columns of endless.telemetry_t: one descriptor per field, so that the writer and
// the reader (load_telemetry) cannot disagree. Private to the monitor library.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "endless/telemetry_t.hpp"

namespace endless
{

struct TelemetryField {
    enum Kind { I8, I16, I32, I64, F32, F64 };
    const char *name;
    Kind kind;
    size_t offset;             // of the field (first element) in telemetry_t
    int count;                 // elements written: 1, 3 (suffixes) or 1 per cable
    const char *const *suffix; // count 3: "x","y","z" or "roll","pitch","yaw"; else null

    // column name of element k (per-cable fields: cable k + 1)
    std::string column(int k) const;
    // element k as CSV text (integers exact, doubles %.17g, floats %.9g: both round-trip)
    std::string format(const telemetry_t &t, int k) const;
    // parse `text` into element k; false if it is not a number of the field's type and range
    bool parse(telemetry_t &t, int k, const std::string &text) const;
};

// utime .. can_tx_enobufs (without the per-cable arrays), in the order of the .lcm file
const std::vector<TelemetryField> &telemetry_scalar_fields();
// the per-cable arrays: length_cmd_m .. drive_state
const std::vector<TelemetryField> &telemetry_cable_fields();

} // namespace endless
