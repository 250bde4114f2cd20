// The known telemetry sequence of the monitor tests: message k (0, 1, ...) is a pure
// function of k, so a test can say exactly what a reader must have seen.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "endless/event_t.hpp"
#include "endless/telemetry_t.hpp"

namespace endless::test
{

struct SequenceSpec {
    int n_cables = 12;
    int decimation = 10;               // cycles per message
    double rate_hz = 100;              // messages per second
    int64_t utime0 = 1700000000000000; // [us] utime of message 0
};

inline telemetry_t sequence_message(const SequenceSpec &s, int64_t k)
{
    telemetry_t t{};
    const double tt = static_cast<double>(k) / s.rate_hz;
    t.utime = s.utime0 + static_cast<int64_t>(std::llround(tt * 1e6));
    t.cycle = k * s.decimation;
    t.decimation = s.decimation;
    t.state = 4;
    t.n_cables = static_cast<int8_t>(s.n_cables);
    t.n_buses = 3;
    t.t_traj_s = tt;
    const double yaw = 0.5 * tt;
    t.position_cmd_m[0] = 0.01 * std::sin(tt);
    t.position_cmd_m[1] = -0.02 * std::cos(tt);
    t.position_cmd_m[2] = 1.5;
    t.rpy_cmd_rad[2] = yaw;
    for (int j = 0; j < 3; j++) {
        t.position_est_m[j] = t.position_cmd_m[j] + 1e-4 * (j + 1) * std::sin(3 * tt);
        t.rpy_est_rad[j] = t.rpy_cmd_rad[j];
    }
    t.tracking_error_m = 1e-4 * (1.5 + std::sin(3 * tt));
    t.f_min_n = 1.0f;
    t.f_max_n = 100.0f;
    for (int i = 0; i < s.n_cables; i++) {
        t.length_cmd_m[i] = static_cast<float>(2.0 + 0.1 * i + 0.05 * std::sin(yaw + i));
        t.length_meas_m[i] = t.length_cmd_m[i] - 1e-5f * static_cast<float>(i);
        t.cable_speed_mps[i] = static_cast<float>(0.025 * std::cos(yaw + i));
        t.force_n[i] = static_cast<float>(30.0 + 2.0 * i + 20.0 * std::sin(yaw + 0.5 * i));
        t.target_pos_cnt[i] = static_cast<int32_t>(100000 * t.length_cmd_m[i]);
        t.actual_pos_cnt[i] = t.target_pos_cnt[i] - i;
        t.torque_offset_permille[i] = static_cast<int16_t>(10 * t.force_n[i]);
        t.torque_actual_permille[i] = static_cast<int16_t>(t.torque_offset_permille[i] - 3);
        t.statusword[i] = 0x1237;
        t.drive_state[i] = 5;
    }
    t.period_us = static_cast<int32_t>(std::llround(1e6 / (s.rate_hz * s.decimation)));
    t.wake_latency_us = static_cast<int32_t>(20 + (k * 37) % 60);
    t.wake_latency_max_us = 79;
    t.compute_us = 40;
    t.compute_max_us = 55;
    t.overruns = 0;
    t.can_tx_frames = k * s.decimation * 15;
    t.can_rx_frames = k * s.decimation * 12;
    return t;
}

inline event_t sequence_event(const SequenceSpec &s, int64_t k, const std::string &text)
{
    event_t e{};
    e.utime = sequence_message(s, k).utime;
    e.cycle = k * s.decimation;
    e.code = 7;
    e.severity = 1;
    e.state = 4;
    e.cable = 3;
    e.bus = 1;
    e.node = 4;
    e.value = 101.5;
    e.limit = 100.0;
    e.text = text;
    return e;
}

template <typename T> std::vector<uint8_t> encode(const T &msg)
{
    std::vector<uint8_t> b(static_cast<size_t>(msg.getEncodedSize()));
    msg.encode(b.data(), 0, static_cast<int>(b.size()));
    return b;
}

// A message that is not a telemetry_t: the first bytes of a valid one (truncated).
inline std::vector<uint8_t> malformed_bytes(const SequenceSpec &s)
{
    std::vector<uint8_t> b = encode(sequence_message(s, 0));
    b.resize(b.size() / 3);
    return b;
}

} // namespace endless::test
