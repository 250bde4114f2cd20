// CSV columns of endless.telemetry_t (telemetry_fields.hpp).
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "telemetry_fields.hpp"

namespace endless
{

namespace
{

const char *const k_xyz[] = {"x", "y", "z"};
const char *const k_rpy[] = {"roll", "pitch", "yaw"};
constexpr int k_per_cable = -1; // count placeholder for per-cable fields

#define ENDLESS_FIELD(name, kind, count, suffix)                                                   \
    TelemetryField                                                                                 \
    {                                                                                              \
        #name, TelemetryField::kind, offsetof(telemetry_t, name), count, suffix                    \
    }

template <typename T> T *at(telemetry_t &t, size_t offset, int k)
{
    return reinterpret_cast<T *>(reinterpret_cast<unsigned char *>(&t) + offset) + k;
}
template <typename T> const T *at(const telemetry_t &t, size_t offset, int k)
{
    return reinterpret_cast<const T *>(reinterpret_cast<const unsigned char *>(&t) + offset) + k;
}

template <typename T> bool parse_int(const std::string &s, T *out)
{
    if (s.empty()) {
        return false;
    }
    char *end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    if (*end != '\0' || errno != 0 || v < std::numeric_limits<T>::min() ||
        v > std::numeric_limits<T>::max()) {
        return false;
    }
    *out = static_cast<T>(v);
    return true;
}

} // namespace

std::string TelemetryField::column(int k) const
{
    if (count == 1) {
        return name;
    }
    if (suffix != nullptr) {
        return std::string(name) + "_" + suffix[k];
    }
    return std::string(name) + "_" + std::to_string(k + 1);
}

std::string TelemetryField::format(const telemetry_t &t, int k) const
{
    char buf[40];
    switch (kind) {
    case I8: return std::to_string(*at<int8_t>(t, offset, k));
    case I16: return std::to_string(*at<int16_t>(t, offset, k));
    case I32: return std::to_string(*at<int32_t>(t, offset, k));
    case I64: return std::to_string(*at<int64_t>(t, offset, k));
    case F32:
        std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(*at<float>(t, offset, k)));
        return buf;
    case F64: std::snprintf(buf, sizeof buf, "%.17g", *at<double>(t, offset, k)); return buf;
    }
    return "";
}

bool TelemetryField::parse(telemetry_t &t, int k, const std::string &s) const
{
    switch (kind) {
    case I8: return parse_int(s, at<int8_t>(t, offset, k));
    case I16: return parse_int(s, at<int16_t>(t, offset, k));
    case I32: return parse_int(s, at<int32_t>(t, offset, k));
    case I64: return parse_int(s, at<int64_t>(t, offset, k));
    case F32:
    case F64: {
        if (s.empty()) {
            return false;
        }
        char *end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (*end != '\0' || !std::isfinite(v)) {
            return false;
        }
        if (kind == F64) {
            *at<double>(t, offset, k) = v;
        } else {
            if (std::fabs(v) > std::numeric_limits<float>::max()) {
                return false;
            }
            *at<float>(t, offset, k) = static_cast<float>(v);
        }
        return true;
    }
    }
    return false;
}

const std::vector<TelemetryField> &telemetry_scalar_fields()
{
    static const std::vector<TelemetryField> f = {
        ENDLESS_FIELD(utime, I64, 1, nullptr),
        ENDLESS_FIELD(cycle, I64, 1, nullptr),
        ENDLESS_FIELD(decimation, I32, 1, nullptr),
        ENDLESS_FIELD(state, I8, 1, nullptr),
        ENDLESS_FIELD(n_cables, I8, 1, nullptr),
        ENDLESS_FIELD(n_buses, I8, 1, nullptr),
        ENDLESS_FIELD(t_traj_s, F64, 1, nullptr),
        ENDLESS_FIELD(position_cmd_m, F64, 3, k_xyz),
        ENDLESS_FIELD(rpy_cmd_rad, F64, 3, k_rpy),
        ENDLESS_FIELD(position_est_m, F64, 3, k_xyz),
        ENDLESS_FIELD(rpy_est_rad, F64, 3, k_rpy),
        ENDLESS_FIELD(tracking_error_m, F64, 1, nullptr),
        ENDLESS_FIELD(f_min_n, F32, 1, nullptr),
        ENDLESS_FIELD(f_max_n, F32, 1, nullptr),
        ENDLESS_FIELD(fd_iterations, I8, 1, nullptr),
        ENDLESS_FIELD(period_us, I32, 1, nullptr),
        ENDLESS_FIELD(wake_latency_us, I32, 1, nullptr),
        ENDLESS_FIELD(wake_latency_max_us, I32, 1, nullptr),
        ENDLESS_FIELD(compute_us, I32, 1, nullptr),
        ENDLESS_FIELD(compute_max_us, I32, 1, nullptr),
        ENDLESS_FIELD(overruns, I64, 1, nullptr),
        ENDLESS_FIELD(can_tx_frames, I64, 1, nullptr),
        ENDLESS_FIELD(can_rx_frames, I64, 1, nullptr),
        ENDLESS_FIELD(can_error_frames, I64, 1, nullptr),
        ENDLESS_FIELD(can_tx_enobufs, I64, 1, nullptr),
    };
    return f;
}

const std::vector<TelemetryField> &telemetry_cable_fields()
{
    static const std::vector<TelemetryField> f = {
        ENDLESS_FIELD(length_cmd_m, F32, k_per_cable, nullptr),
        ENDLESS_FIELD(length_meas_m, F32, k_per_cable, nullptr),
        ENDLESS_FIELD(cable_speed_mps, F32, k_per_cable, nullptr),
        ENDLESS_FIELD(force_n, F32, k_per_cable, nullptr),
        ENDLESS_FIELD(target_pos_cnt, I32, k_per_cable, nullptr),
        ENDLESS_FIELD(actual_pos_cnt, I32, k_per_cable, nullptr),
        ENDLESS_FIELD(torque_offset_permille, I16, k_per_cable, nullptr),
        ENDLESS_FIELD(torque_actual_permille, I16, k_per_cable, nullptr),
        ENDLESS_FIELD(statusword, I16, k_per_cable, nullptr),
        ENDLESS_FIELD(drive_state, I8, k_per_cable, nullptr),
    };
    return f;
}

} // namespace endless
