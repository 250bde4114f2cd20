#include "endless/host/orientation.hpp"

#include <Eigen/Geometry>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "endless/host/error.hpp"

namespace endless
{

Eigen::Matrix3d Orientation::R() const
{
    return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

namespace
{

[[noreturn]] void bad(const std::string &spec, const std::string &why)
{
    throw InputError("orientation '" + spec + "': " + why +
                     " (expected constant | rpy:R,P,Y | yaw:N | "
                     "range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N)");
}

constexpr double k_pi = 3.14159265358979323846;
constexpr double k_angle_limit = 4 * k_pi;

double number(const std::string &spec, const std::string &t, bool *degrees)
{
    try {
        return parse_angle(t, "", k_angle_limit, degrees);
    } catch (const InputError &e) {
        bad(spec, std::string(e.what()).substr(2));
    }
}

long count(const std::string &spec, const std::string &t, long max)
{
    errno = 0;
    char *end = nullptr;
    long v = std::strtol(t.c_str(), &end, 10);
    if (t.empty() || *end != '\0' || errno != 0 || v < 1 || v > max) {
        bad(spec, "'" + t + "' is not a count in [1, " + std::to_string(max) + "]");
    }
    return v;
}

std::vector<std::string> split(const std::string &s, char sep)
{
    std::vector<std::string> out;
    std::string item;
    std::stringstream ss(s);
    while (std::getline(ss, item, sep)) {
        out.push_back(item);
    }
    if (!s.empty() && s.back() == sep) {
        out.push_back("");
    }
    return out;
}

std::string shorten(const std::string &t)
{
    return t.size() <= 24 ? t : t.substr(0, 20) + "...";
}

} // namespace

double parse_angle(const std::string &text, const std::string &what, double limit_rad,
                   bool *degrees)
{
    std::string t = text;
    double scale = 1;
    bool deg = false;
    if (t.size() > 3 && t.compare(t.size() - 3, 3, "deg") == 0) {
        t.resize(t.size() - 3);
        scale = k_pi / 180;
        deg = true;
    } else if (t.size() > 3 && t.compare(t.size() - 3, 3, "rad") == 0) {
        t.resize(t.size() - 3);
    }
    errno = 0;
    char *end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != '\0' || errno != 0 || !std::isfinite(v) ||
        std::isspace(static_cast<unsigned char>(t[0]))) {
        throw InputError(what + ": '" + shorten(text) +
                         "' is not an angle (a finite number, plain = rad, or with deg / rad)");
    }
    const double rad = v * scale;
    if (!(std::fabs(rad) <= limit_rad)) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%s: angle %.6g %s is outside [-%.6g, %.6g] rad%s",
                      what.c_str(), v, deg ? "deg" : "rad", limit_rad, limit_rad,
                      deg ? "" : " (plain numbers are radians: write e.g. 90deg for degrees)");
        throw InputError(buf);
    }
    if (degrees != nullptr && deg) {
        *degrees = true;
    }
    return rad;
}

std::string OrientationSet::format_angle(double rad) const
{
    char buf[48];
    if (degrees) {
        std::snprintf(buf, sizeof buf, "%.6g deg", rad * 180 / k_pi);
    } else {
        std::snprintf(buf, sizeof buf, "%.6g rad", rad);
    }
    return buf;
}

OrientationSet OrientationSet::parse(const std::string &spec)
{
    OrientationSet set;
    set.spec = spec;
    const double pi = k_pi;
    if (spec == "constant") {
        set.items.push_back({});
        return set;
    }
    size_t colon = spec.find(':');
    if (colon == std::string::npos) {
        bad(spec, "unknown kind");
    }
    const std::string kind = spec.substr(0, colon);
    const std::string rest = spec.substr(colon + 1);
    if (kind == "yaw") {
        long n = count(spec, rest, 1000000);
        for (long k = 0; k < n; k++) {
            Orientation o;
            o.yaw = -pi + 2.0 * pi * static_cast<double>(k) / static_cast<double>(n);
            set.items.push_back(o);
        }
    } else if (kind == "rpy") {
        auto v = split(rest, ',');
        if (v.size() != 3) {
            bad(spec, "rpy needs three angles");
        }
        const double r = number(spec, v[0], &set.degrees), p = number(spec, v[1], &set.degrees);
        set.items.push_back({r, p, number(spec, v[2], &set.degrees)});
    } else if (kind == "range") {
        double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
        long n[3] = {1, 1, 1};
        bool seen[3] = {false, false, false};
        for (const auto &part : split(rest, ',')) {
            size_t eq = part.find('=');
            if (eq == std::string::npos) {
                bad(spec, "'" + part + "' is not axis=A:B:N");
            }
            const std::string axis = part.substr(0, eq);
            int a = axis == "roll" ? 0 : axis == "pitch" ? 1 : axis == "yaw" ? 2 : -1;
            if (a < 0) {
                bad(spec, "unknown axis '" + axis + "'");
            }
            if (seen[a]) {
                bad(spec, "axis '" + axis + "' given twice");
            }
            seen[a] = true;
            auto v = split(part.substr(eq + 1), ':');
            if (v.size() != 3) {
                bad(spec, "'" + part + "' is not axis=A:B:N");
            }
            lo[a] = number(spec, v[0], &set.degrees);
            hi[a] = number(spec, v[1], &set.degrees);
            n[a] = count(spec, v[2], 100000);
            if (!(std::fabs(hi[a] - lo[a]) <= k_angle_limit)) {
                bad(spec, "axis '" + axis + "' spans more than 4 pi");
            }
        }
        if (n[0] * n[1] * n[2] > 10000000) {
            bad(spec, "more than 10^7 orientations");
        }
        auto at = [&](int a, long i) {
            return n[a] == 1 ? lo[a]
                             : lo[a] + (hi[a] - lo[a]) * static_cast<double>(i) /
                                           static_cast<double>(n[a] - 1);
        };
        for (long i = 0; i < n[0]; i++) {
            for (long j = 0; j < n[1]; j++) {
                for (long k = 0; k < n[2]; k++) {
                    set.items.push_back({at(0, i), at(1, j), at(2, k)});
                }
            }
        }
    } else {
        bad(spec, "unknown kind '" + kind + "'");
    }
    return set;
}

} // namespace endless
