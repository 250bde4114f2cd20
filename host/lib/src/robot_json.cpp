// Robot description JSON (docs/robot-format.md): strict loader and canonical writer.
//
// The loader parses with a SAX handler of its own rather than json::parse so that it can
// report a line and column for every syntax error (including number overflow, which
// nlohmann reports without a position), reject duplicate keys (json::parse keeps the last
// one silently) and keep the document's key order, so that unknown and missing fields are
// reported in the order of the file. The result is converted into a local Robot that is returned
// only when every check and Robot::model() have passed: nothing is half-loaded.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "endless/host/error.hpp"
#include "endless/host/output.hpp"
#include "endless/host/robot.hpp"
#include "endless/image.h"
#include "endless/image_layout.h"

namespace endless
{

namespace
{

using Json = nlohmann::ordered_json;

// Largest robot description read from a file; a real one is a few kB, and the limit keeps
// `endless robot check /dev/zero` from reading forever.
constexpr size_t k_max_file_bytes = 16u << 20;
constexpr int k_max_depth = 64;
// Linux network interface names (SocketCAN buses) are at most IFNAMSIZ - 1 bytes.
constexpr size_t k_max_bus_name = 15;
constexpr double k_min_band_n = 1e-3; // f_max - f_min, as the core requires (model.c)

// ---------------------------------------------------------------------------------------
// Parsing: SAX handler building an ordered DOM

class Builder : public nlohmann::json_sax<Json>
{
  public:
    explicit Builder(Json &root) : root_(root) {}

    bool null() override { return value(Json(nullptr)); }
    bool boolean(bool v) override { return value(Json(v)); }
    bool number_integer(number_integer_t v) override { return value(Json(v)); }
    bool number_unsigned(number_unsigned_t v) override { return value(Json(v)); }
    bool number_float(number_float_t v, const string_t &) override { return value(Json(v)); }
    bool string(string_t &v) override { return value(Json(std::move(v))); }
    bool binary(binary_t &) override { return refuse("binary values are not JSON"); }
    bool start_object(std::size_t) override { return open(Json::object()); }
    bool start_array(std::size_t) override { return open(Json::array()); }
    bool end_object() override { return close(); }
    bool end_array() override { return close(); }

    bool key(string_t &k) override
    {
        Frame &f = stack_.back();
        if (f.node->contains(k)) {
            error_path_ = f.path;
            error_ = "duplicate field '" + short_value(k) + "'";
            return false;
        }
        f.key = k;
        return true;
    }

    bool parse_error(std::size_t position, const std::string &last_token,
                     const nlohmann::detail::exception &ex) override
    {
        syntax_ = true;
        position_ = position;
        // number overflow (406) is reported after the whole token: point at its start
        overflow_ = ex.id == 406;
        token_size_ = last_token.size();
        std::string what = ex.what();
        size_t cut = what.find("column ");
        if (cut != std::string::npos) {
            cut = what.find(": ", cut);
        } else {
            cut = what.find("] ");
        }
        error_ = clip_last_read(cut == std::string::npos ? what : what.substr(cut + 2));
        return false;
    }

    // nlohmann quotes the whole token read so far ("last read: '...'", "number overflow
    // parsing '...'"), which can be a file's worth of whitespace or digits: keep its last 40
    // characters, bytes outside printable ASCII as \xNN.
    static std::string clip_last_read(const std::string &what)
    {
        size_t at = std::string::npos;
        for (const char *tag : {"last read: '", "parsing '"}) {
            const size_t k = what.find(tag);
            if (k != std::string::npos) {
                at = k + std::strlen(tag);
                break;
            }
        }
        const size_t end = what.rfind('\'');
        if (at == std::string::npos || end == std::string::npos || end < at) {
            return what;
        }
        std::string token = what.substr(at, end - at);
        std::string shown;
        if (token.size() > 40) {
            token = token.substr(token.size() - 40);
            shown = "...";
        }
        for (unsigned char ch : token) {
            if (ch >= 0x20 && ch < 0x7F) {
                shown += static_cast<char>(ch);
            } else {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\x%02X", ch);
                shown += buf;
            }
        }
        return what.substr(0, at) + shown + what.substr(end);
    }

    // The message after "SOURCE: " for a failed parse.
    std::string message(const std::string &text) const
    {
        if (!syntax_) {
            return error_path_.empty() ? error_ : error_path_ + ": " + error_;
        }
        size_t idx = position_ > 0 ? position_ - 1 : 0;
        if (overflow_ && position_ >= token_size_) {
            idx = position_ - token_size_;
        }
        // idx: 0-based byte offset of the offending character (text.size() at the end)
        idx = std::min(idx, text.size());
        const auto head = text.begin() + static_cast<std::ptrdiff_t>(idx);
        const size_t line = 1 + static_cast<size_t>(std::count(text.begin(), head, '\n'));
        const size_t line_start = idx == 0 ? 0 : text.rfind('\n', idx - 1) + 1; // npos + 1 == 0
        const size_t column = idx - line_start + 1;
        std::ostringstream s;
        s << "invalid JSON at line " << line << ", column " << column << ": " << error_;
        return s.str();
    }

  private:
    struct Frame {
        Json *node;
        std::string path;
        std::string key;
    };

    bool refuse(const std::string &msg)
    {
        error_ = msg;
        return false;
    }

    // where the next value goes, and its path
    std::pair<Json *, std::string> slot()
    {
        if (stack_.empty()) {
            return {&root_, ""};
        }
        Frame &f = stack_.back();
        if (f.node->is_array()) {
            std::string path = f.path + "[" + std::to_string(f.node->size()) + "]";
            f.node->push_back(Json());
            return {&f.node->back(), path};
        }
        // keys are not checked yet: shown shortened and escaped
        std::string path = f.path.empty() ? short_value(f.key) : f.path + "." + short_value(f.key);
        Json &slot = (*f.node)[f.key];
        return {&slot, path};
    }

    bool value(Json v)
    {
        *slot().first = std::move(v);
        return true;
    }

    bool open(Json container)
    {
        if (stack_.size() >= static_cast<size_t>(k_max_depth)) {
            error_path_ = stack_.back().path;
            error_ = "nested deeper than " + std::to_string(k_max_depth) + " levels";
            return false;
        }
        auto s = slot();
        *s.first = std::move(container);
        stack_.push_back(Frame{s.first, s.second, ""});
        return true;
    }

    bool close()
    {
        stack_.pop_back();
        return true;
    }

    Json &root_;
    std::vector<Frame> stack_;
    bool syntax_ = false;
    bool overflow_ = false;
    size_t position_ = 0;
    size_t token_size_ = 0;
    std::string error_path_;
    std::string error_;
};

// ---------------------------------------------------------------------------------------
// Checking: every failure throws InputError("SOURCE: PATH: expected ..., found ...")

std::string fmt(double v)
{
    std::string s = Json(v).dump();
    if (s.size() > 2 && s.compare(s.size() - 2, 2, ".0") == 0) {
        s.resize(s.size() - 2);
    }
    return s;
}

// a bound computed from the input (f_min + 0.001): no round-trip digits
std::string fmt_bound(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

std::string describe(const Json &v)
{
    switch (v.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return v.get<bool>() ? "true" : "false";
    case Json::value_t::number_integer:
        // the lexer reads a non-negative integer as unsigned, so a signed 0 was written "-0"
        return v.get<long long>() == 0 ? "-0" : v.dump();
    case Json::value_t::number_float: // as written: "1.0" where an integer is expected
    case Json::value_t::number_unsigned: return v.dump();
    case Json::value_t::string: {
        std::string s = v.get<std::string>();
        if (s.size() > 40) {
            s = s.substr(0, 37) + "...";
        }
        return "string " + Json(s).dump(-1, ' ', false, Json::error_handler_t::replace);
    }
    case Json::value_t::array: return "an array of " + std::to_string(v.size());
    case Json::value_t::object: return "an object";
    default: return v.type_name();
    }
}

size_t edit_distance(const std::string &a, const std::string &b)
{
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); j++) {
        row[j] = j;
    }
    for (size_t i = 1; i <= a.size(); i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); j++) {
            size_t up = row[j];
            size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + cost});
            diag = up;
        }
    }
    return row[b.size()];
}

class Checker
{
  public:
    explicit Checker(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void fail(const std::string &path, const std::string &msg) const
    {
        throw InputError(source_ + ": " + (path.empty() ? msg : path + ": " + msg));
    }
    [[noreturn]] void expected(const std::string &path, const std::string &what,
                               const Json &found) const
    {
        fail(path, "expected " + what + ", found " + describe(found));
    }

    // An object with exactly the given fields (`optional` ones may be absent).
    void object(const Json &v, const std::string &path, const std::string &what,
                const std::vector<std::string> &required,
                const std::vector<std::string> &optional = {}) const
    {
        if (!v.is_object()) {
            expected(path, what, v);
        }
        for (const auto &item : v.items()) {
            const std::string &k = item.key();
            if (std::find(required.begin(), required.end(), k) != required.end() ||
                std::find(optional.begin(), optional.end(), k) != optional.end()) {
                continue;
            }
            std::string msg = "unknown field '" + short_value(k) + "'";
            std::string best;
            size_t best_d = 3;
            for (const auto *list : {&required, &optional}) {
                for (const auto &name : *list) {
                    size_t d = edit_distance(k, name);
                    if (d < best_d) {
                        best_d = d;
                        best = name;
                    }
                }
            }
            if (!best.empty() && k.size() > 2) {
                msg += " (did you mean '" + best + "'?)";
            }
            fail(path, msg);
        }
        for (const auto &k : required) {
            if (!v.contains(k)) {
                fail(path, "missing field '" + k + "'");
            }
        }
    }

    double number(const Json &v, const std::string &path) const
    {
        if (!v.is_number()) {
            expected(path, "a number", v);
        }
        double x = v.get<double>();
        if (!std::isfinite(x)) { // the parser rejects overflow; this guards other callers
            expected(path, "a finite number", v);
        }
        return x;
    }
    double at_least(const Json &v, const std::string &path, double lo) const
    {
        double x = v.is_number() ? v.get<double>() : std::nan("");
        if (!(x >= lo) || !std::isfinite(x)) {
            expected(path, "a number >= " + fmt(lo), v);
        }
        return x;
    }
    double positive(const Json &v, const std::string &path) const
    {
        double x = v.is_number() ? v.get<double>() : std::nan("");
        if (!(x > 0) || !std::isfinite(x)) {
            expected(path, "a number > 0", v);
        }
        return x;
    }
    double in_range(const Json &v, const std::string &path, double lo, double hi,
                    const std::string &what) const
    {
        double x = v.is_number() ? v.get<double>() : std::nan("");
        if (!(x >= lo && x <= hi)) {
            expected(path, what, v);
        }
        return x;
    }
    long long integer(const Json &v, const std::string &path, long long lo, long long hi,
                      const std::string &what) const
    {
        bool ok = false;
        long long x = 0;
        if (v.is_number_unsigned()) {
            auto u = v.get<unsigned long long>();
            ok = u <= static_cast<unsigned long long>(hi);
            x = ok ? static_cast<long long>(u) : 0;
        } else if (v.is_number_integer()) {
            x = v.get<long long>();
            ok = true;
        }
        if (!ok || x < lo || x > hi) {
            expected(path, what, v);
        }
        return x;
    }
    std::string string(const Json &v, const std::string &path, const std::string &what) const
    {
        if (!v.is_string() || v.get_ref<const std::string &>().empty()) {
            expected(path, what, v);
        }
        return v.get<std::string>();
    }
    bool boolean(const Json &v, const std::string &path) const
    {
        if (!v.is_boolean()) {
            expected(path, "true or false", v);
        }
        return v.get<bool>();
    }
    // n finite numbers with |x| <= limit
    std::vector<double> numbers(const Json &v, const std::string &path, size_t n, double limit,
                                const std::string &unit) const
    {
        std::string what = "an array of " + std::to_string(n) + " finite numbers";
        if (!v.is_array()) {
            expected(path, what, v);
        }
        if (v.size() != n) {
            fail(path, "expected " + what + ", found an array of " + std::to_string(v.size()));
        }
        std::vector<double> out;
        for (size_t k = 0; k < n; k++) {
            std::string p = path + "[" + std::to_string(k) + "]";
            double x = number(v[k], p);
            if (std::fabs(x) > limit) {
                expected(p, "a number in [-" + fmt(limit) + ", " + fmt(limit) + "]" + unit, v[k]);
            }
            out.push_back(x);
        }
        return out;
    }
    Eigen::Vector3d point(const Json &v, const std::string &path) const
    {
        auto x = numbers(v, path, 3, ENDLESS_MODEL_MAX_COORD_M, " (m)");
        return Eigen::Vector3d(x[0], x[1], x[2]);
    }

    const std::string &source() const { return source_; }

  private:
    std::string source_;
};

// An integer in lo..hi written as a JSON integer or as a "0x..." string (CANopen objects and
// identities are usually given in hex).
long long id_integer(const Checker &c, const Json &v, const std::string &path, long long lo,
                     long long hi, const std::string &what)
{
    if (v.is_string()) {
        const std::string &t = v.get_ref<const std::string &>();
        if (t.size() > 2 && t.size() <= 10 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X') &&
            t.find_first_not_of("0123456789abcdefABCDEF", 2) == std::string::npos) {
            const long long x = std::stoll(t.substr(2), nullptr, 16);
            if (x >= lo && x <= hi) {
                return x;
            }
        }
        c.expected(path, what, v);
    }
    return c.integer(v, path, lo, hi, what);
}

const char *k_pay_out = "paying_out";
const char *k_reel_in = "reeling_in";

bool direction(const Checker &c, const Json &v, const std::string &path)
{
    if (v.is_string() && v.get_ref<const std::string &>() == k_pay_out) {
        return false;
    }
    if (v.is_string() && v.get_ref<const std::string &>() == k_reel_in) {
        return true;
    }
    c.expected(path, std::string("\"") + k_pay_out + "\" or \"" + k_reel_in + "\"", v);
}

DriveProfile parse_drive(const Checker &c, const Json &v, const std::string &path)
{
    c.object(v, path, "a drive object", {},
             {"identity", "position_grows", "torque_positive", "rpdo_transmission_type",
              "tpdo_transmission_type", "home_cnt", "sdo"});
    DriveProfile d;
    const long long u32 = 0xFFFFFFFFll;
    const std::string u32what = "an integer in 0..4294967295 (or a \"0x...\" string)";
    if (v.contains("identity")) {
        const Json &id = v["identity"];
        const std::string p = path + ".identity";
        c.object(id, p, "an identity object", {"vendor_id", "product_code"},
                 {"revision", "serial"});
        d.check_identity = true;
        d.vendor_id = static_cast<uint32_t>(
            id_integer(c, id["vendor_id"], p + ".vendor_id", 0, u32, u32what));
        d.product_code = static_cast<uint32_t>(
            id_integer(c, id["product_code"], p + ".product_code", 0, u32, u32what));
        if (id.contains("revision")) {
            d.check_revision = true;
            d.revision = static_cast<uint32_t>(
                id_integer(c, id["revision"], p + ".revision", 0, u32, u32what));
        }
        if (id.contains("serial")) {
            d.check_serial = true;
            d.serial =
                static_cast<uint32_t>(id_integer(c, id["serial"], p + ".serial", 0, u32, u32what));
        }
    }
    if (v.contains("position_grows")) {
        d.reverse_position = direction(c, v["position_grows"], path + ".position_grows");
    }
    if (v.contains("torque_positive")) {
        d.reverse_torque = direction(c, v["torque_positive"], path + ".torque_positive");
    }
    if (v.contains("rpdo_transmission_type")) {
        d.rpdo_type = static_cast<int>(c.integer(v["rpdo_transmission_type"],
                                                 path + ".rpdo_transmission_type", 1, 240,
                                                 "a synchronous transmission type, 1..240"));
    }
    if (v.contains("tpdo_transmission_type")) {
        d.tpdo_type = static_cast<int>(c.integer(v["tpdo_transmission_type"],
                                                 path + ".tpdo_transmission_type", 1, 240,
                                                 "a synchronous transmission type, 1..240"));
    }
    if (v.contains("home_cnt")) {
        d.home_cnt =
            static_cast<int32_t>(c.integer(v["home_cnt"], path + ".home_cnt", -(1ll << 30),
                                           1ll << 30, "an integer in -1073741824..1073741824"));
    }
    if (v.contains("sdo")) {
        const Json &list = v["sdo"];
        const std::string p = path + ".sdo";
        if (!list.is_array() || list.size() > ENDLESS_IMAGE_DRIVE_MAX_SDO) {
            c.expected(p,
                       "an array of at most " + std::to_string(ENDLESS_IMAGE_DRIVE_MAX_SDO) +
                           " SDO writes",
                       list);
        }
        for (size_t k = 0; k < list.size(); k++) {
            const std::string q = p + "[" + std::to_string(k) + "]";
            const Json &w = list[k];
            c.object(w, q, "an SDO write object", {"index", "subindex", "size", "value"});
            DriveSdo s;
            s.index = static_cast<uint16_t>(
                id_integer(c, w["index"], q + ".index", 0x1000, 0xFFFF,
                           "an object index in 0x1000..0xFFFF, not a PDO object 0x1400..0x1BFF"));
            if (s.index >= 0x1400 && s.index <= 0x1BFF) {
                c.expected(q + ".index",
                           "an object index in 0x1000..0xFFFF, not a PDO object 0x1400..0x1BFF "
                           "(the start-up configures the PDOs)",
                           w["index"]);
            }
            s.subindex = static_cast<uint8_t>(
                id_integer(c, w["subindex"], q + ".subindex", 0, 255, "a subindex in 0..255"));
            const long long size = c.integer(w["size"], q + ".size", 1, 4, "1, 2 or 4 (bytes)");
            if (size == 3) {
                c.expected(q + ".size", "1, 2 or 4 (bytes)", w["size"]);
            }
            s.size = static_cast<uint8_t>(size);
            const long long top = (1ll << (8 * size)) - 1;
            s.value = static_cast<uint32_t>(
                id_integer(c, w["value"], q + ".value", 0, top,
                           "an unsigned value of " + std::to_string(size) + " bytes, 0.." +
                               std::to_string(top) + " (or a \"0x...\" string)"));
            d.sdo.push_back(s);
        }
    }
    return d;
}

Json drive_to_json(const DriveProfile &d)
{
    Json j = Json::object();
    auto hex = [](uint32_t v, int digits) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
        return std::string(buf);
    };
    if (d.check_identity) {
        Json id = Json::object();
        id["vendor_id"] = hex(d.vendor_id, 8);
        id["product_code"] = hex(d.product_code, 8);
        if (d.check_revision) {
            id["revision"] = hex(d.revision, 8);
        }
        if (d.check_serial) {
            id["serial"] = hex(d.serial, 8);
        }
        j["identity"] = id;
    }
    j["position_grows"] = d.reverse_position ? k_reel_in : k_pay_out;
    j["torque_positive"] = d.reverse_torque ? k_reel_in : k_pay_out;
    j["rpdo_transmission_type"] = d.rpdo_type;
    j["tpdo_transmission_type"] = d.tpdo_type;
    j["home_cnt"] = d.home_cnt;
    if (!d.sdo.empty()) {
        Json list = Json::array();
        for (const auto &s : d.sdo) {
            Json w = Json::object();
            w["index"] = hex(s.index, 4);
            w["subindex"] = s.subindex;
            w["size"] = s.size;
            w["value"] = hex(s.value, 2 * s.size);
            list.push_back(w);
        }
        j["sdo"] = list;
    }
    return j;
}

const char *const k_brake_modes[3] = {"drive", "controlword", "output"};

// "brake": {"mode": "drive" | "controlword" | "output", "engage_ms": 0..2000,
//           "release_ms": 0..2000} (times only with the master commanding the brake)
Brake parse_brake(const Checker &c, const Json &v, const std::string &path)
{
    c.object(v, path, "a brake object", {"mode"}, {"engage_ms", "release_ms"});
    Brake b;
    const Json &m = v["mode"];
    bool known = false;
    for (int k = 0; k < 3; k++) {
        if (m.is_string() && m.get_ref<const std::string &>() == k_brake_modes[k]) {
            b.mode = static_cast<Brake::Mode>(k);
            known = true;
        }
    }
    if (!known) {
        c.expected(path + ".mode", "\"drive\", \"controlword\" or \"output\"", m);
    }
    const long long tmax = ENDLESS_IMAGE_BRAKE_MAX_MS;
    const std::string range = "an integer in 0.." + std::to_string(tmax) + " (ms)";
    int *const t[2] = {&b.engage_ms, &b.release_ms};
    const char *const key[2] = {"engage_ms", "release_ms"};
    for (int k = 0; k < 2; k++) {
        if (!v.contains(key[k])) {
            continue;
        }
        const std::string p = path + "." + key[k];
        *t[k] = static_cast<int>(c.integer(v[key[k]], p, 0, tmax, range));
        if (b.mode == Brake::Mode::drive && *t[k] != 0) {
            c.expected(p, "0 or no field with \"mode\": \"drive\" (the drive times its own brake)",
                       v[key[k]]);
        }
    }
    return b;
}

// "force_monitor": {"slack_margin_n": [0, f_min], "overload_margin_n": [0, f_max],
//                   "filter_ms": (checked against control.rate_hz in convert)}; a field left
// out gets the firmware's default
ForceMonitor parse_force_monitor(const Checker &c, const Json &v, const std::string &path,
                                 double f_min, double f_max)
{
    c.object(v, path, "a force_monitor object", {},
             {"slack_margin_n", "overload_margin_n", "filter_ms"});
    ForceMonitor fm;
    fm.given = true;
    fm.slack_margin_n = ENDLESS_IMAGE_FM_DEFAULT_SLACK_FRACTION * f_min;
    fm.overload_margin_n = ENDLESS_IMAGE_FM_DEFAULT_OVERLOAD_FRACTION * f_max;
    fm.filter_ms = ENDLESS_IMAGE_FM_DEFAULT_FILTER_MS;
    if (v.contains("slack_margin_n")) {
        fm.slack_margin_n = c.in_range(v["slack_margin_n"], path + ".slack_margin_n", 0.0, f_min,
                                       "a number in [0, f_min] = [0, " + fmt_bound(f_min) +
                                           "] (N; the slack limit f_min - " + "margin stays >= 0)");
    }
    if (v.contains("overload_margin_n")) {
        fm.overload_margin_n =
            c.in_range(v["overload_margin_n"], path + ".overload_margin_n", 0.0, f_max,
                       "a number in [0, f_max] = [0, " + fmt_bound(f_max) +
                           "] (N; the overload limit f_max + margin at most 2 f_max)");
    }
    if (v.contains("filter_ms")) {
        fm.filter_ms = c.positive(v["filter_ms"], path + ".filter_ms");
    }
    return fm;
}

Winch parse_winch(const Checker &c, const Json &v, const std::string &path, size_t nbus)
{
    c.object(v, path, "a winch object",
             {"bus", "node", "drum_radius_m", "gear_ratio", "encoder_counts_per_rev",
              "rated_torque_nm", "max_speed_mps", "max_accel_mps2"},
             {"drive", "brake", "force_monitor"});
    Winch w;
    const std::string bus_range = nbus == 1 ? "0" : "0.." + std::to_string(nbus - 1);
    w.bus = static_cast<int>(
        c.integer(v["bus"], path + ".bus", 0, static_cast<long long>(nbus) - 1,
                  "a bus index in " + bus_range + " (buses[] has " + std::to_string(nbus) + ")"));
    w.node = static_cast<int>(
        c.integer(v["node"], path + ".node", 1, 127, "a CANopen node id, an integer in 1..127"));
    w.drum_radius_m = c.positive(v["drum_radius_m"], path + ".drum_radius_m");
    w.gear_ratio = c.positive(v["gear_ratio"], path + ".gear_ratio");
    w.encoder_counts_per_rev = static_cast<int32_t>(
        c.integer(v["encoder_counts_per_rev"], path + ".encoder_counts_per_rev", 1,
                  std::numeric_limits<int32_t>::max(), "an integer in 1..2147483647"));
    w.rated_torque_nm = c.positive(v["rated_torque_nm"], path + ".rated_torque_nm");
    w.max_speed_mps = c.positive(v["max_speed_mps"], path + ".max_speed_mps");
    w.max_accel_mps2 = c.positive(v["max_accel_mps2"], path + ".max_accel_mps2");
    if (v.contains("drive")) {
        w.drive = parse_drive(c, v["drive"], path + ".drive");
    }
    if (v.contains("brake")) {
        w.brake = parse_brake(c, v["brake"], path + ".brake");
    }
    return w;
}

// "pulley": {"axis": unit vector (norm 1 within 1e-3, stored normalised), "radius_m": [1e-3, 1]}
void parse_pulley(const Checker &c, const Json &v, const std::string &path, Cable &cable)
{
    c.object(v, path, "a pulley object", {"axis", "radius_m"});
    auto w = c.numbers(v["axis"], path + ".axis", 3, 1.01, "");
    Eigen::Vector3d axis(w[0], w[1], w[2]);
    const double n = axis.norm();
    if (!(n >= 0.999 && n <= 1.001)) {
        c.fail(path + ".axis", "expected a unit vector (norm 1 within 1e-3), found norm " + fmt(n));
    }
    cable.pulley = true;
    cable.pulley_axis = axis / n;
    cable.pulley_radius_m =
        c.in_range(v["radius_m"], path + ".radius_m", 1e-3, 1.0, "a number in [0.001, 1] (m)");
}

Cable parse_cable(const Checker &c, const Json &v, const std::string &path, size_t nbus)
{
    c.object(v, path, "a cable object", {"base", "platform", "f_min", "f_max", "winch"},
             {"pulley", "ea_n", "mass_per_m_kg"});
    Cable cable;
    cable.base = c.point(v["base"], path + ".base");
    cable.platform = c.point(v["platform"], path + ".platform");
    cable.f_min = c.at_least(v["f_min"], path + ".f_min", 0.0);
    const double lo = cable.f_min + k_min_band_n;
    const double hi = ENDLESS_MODEL_MAX_FORCE_N;
    cable.f_max = c.in_range(v["f_max"], path + ".f_max", lo, hi,
                             "a number in [f_min + 0.001, " + fmt(hi) + "] = [" + fmt_bound(lo) +
                                 ", " + fmt(hi) + "]");
    cable.winch = parse_winch(c, v["winch"], path + ".winch", nbus);
    if (v["winch"].contains("force_monitor")) {
        cable.winch.force_monitor =
            parse_force_monitor(c, v["winch"]["force_monitor"], path + ".winch.force_monitor",
                                cable.f_min, cable.f_max);
    }
    if (v.contains("pulley")) {
        parse_pulley(c, v["pulley"], path + ".pulley", cable);
    }
    if (v.contains("ea_n")) {
        cable.ea_n = c.in_range(v["ea_n"], path + ".ea_n", 1.0, 1e9, "a number in [1, 1e9] (N)");
    }
    if (v.contains("mass_per_m_kg")) {
        cable.mass_per_m_kg = c.in_range(v["mass_per_m_kg"], path + ".mass_per_m_kg", 1e-9, 10.0,
                                         "a number in (0, 10] (kg/m)");
    }
    return cable;
}

bool valid_bus_name(const std::string &s)
{
    if (s.empty() || s.size() > k_max_bus_name || s == "." || s == "..") {
        return false;
    }
    for (unsigned char ch : s) {
        if (ch <= ' ' || ch >= 0x7f || ch == '/' || ch == ':') {
            return false;
        }
    }
    return true;
}

Robot convert(const Checker &c, const Json &doc)
{
    if (!doc.is_object()) {
        c.fail("",
               std::string("expected a JSON object at the top level, found ") + doc.type_name());
    }
    c.object(doc, "", "a JSON object", {"name", "cables", "platform", "frame", "buses", "control"},
             {"wrench", "cable_diameter_m"});
    Robot r;
    r.name = c.string(doc["name"], "name", "a non-empty string");
    check_robot_name(r.name, c.source() + ": name");

    // buses first: the winches refer to them
    const Json &buses = doc["buses"];
    if (!buses.is_array() || buses.empty()) {
        c.expected("buses", "an array of 1 or more bus objects", buses);
    }
    for (size_t b = 0; b < buses.size(); b++) {
        const std::string p = "buses[" + std::to_string(b) + "]";
        const Json &v = buses[b];
        c.object(v, p, "a bus object", {"name", "bitrate", "fd"}, {"fd_data_bitrate"});
        CanBus bus;
        bus.name = c.string(v["name"], p + ".name", "a network interface name");
        if (!valid_bus_name(bus.name)) {
            c.expected(p + ".name",
                       "a network interface name (1 to 15 printable ASCII characters, no "
                       "space, '/' or ':')",
                       v["name"]);
        }
        for (size_t o = 0; o < b; o++) {
            if (r.buses[o].name == bus.name) {
                c.fail(p + ".name", "duplicate bus name '" + bus.name + "' (also buses[" +
                                        std::to_string(o) + "])");
            }
        }
        bus.bitrate = static_cast<int>(c.integer(v["bitrate"], p + ".bitrate", 1,
                                                 std::numeric_limits<int>::max(),
                                                 "a bitrate in bit/s, an integer > 0"));
        bus.fd = c.boolean(v["fd"], p + ".fd");
        if (v.contains("fd_data_bitrate")) {
            const std::string what = "a data bitrate in bit/s >= bitrate (" +
                                     std::to_string(bus.bitrate) + ") on a bus with \"fd\": true";
            bus.fd_data_bitrate =
                static_cast<int>(c.integer(v["fd_data_bitrate"], p + ".fd_data_bitrate",
                                           bus.bitrate, std::numeric_limits<int>::max(), what));
            if (!bus.fd) {
                c.expected(p + ".fd_data_bitrate", what, v["fd_data_bitrate"]);
            }
        }
        r.buses.push_back(bus);
    }

    const Json &cables = doc["cables"];
    const std::string count = std::to_string(ENDLESS_MIN_CABLES) + " to " +
                              std::to_string(ENDLESS_MAX_CABLES) + " cables";
    if (!cables.is_array()) {
        c.expected("cables", "an array of " + count, cables);
    }
    if (cables.size() < ENDLESS_MIN_CABLES || cables.size() > ENDLESS_MAX_CABLES) {
        c.fail("cables", "expected an array of " + count + ", found an array of " +
                             std::to_string(cables.size()));
    }
    for (size_t i = 0; i < cables.size(); i++) {
        const std::string p = "cables[" + std::to_string(i) + "]";
        Cable cable = parse_cable(c, cables[i], p, r.buses.size());
        for (size_t o = 0; o < i; o++) {
            const Winch &w = r.cables[o].winch;
            if (w.bus == cable.winch.bus && w.node == cable.winch.node) {
                c.fail(p + ".winch.node", "expected a node id not yet used on bus " +
                                              std::to_string(w.bus) + " ('" + r.buses[w.bus].name +
                                              "'), found " + std::to_string(w.node) +
                                              " (also cables[" + std::to_string(o) + "])");
            }
        }
        r.cables.push_back(cable);
    }

    const Json &platform = doc["platform"];
    c.object(platform, "platform", "a platform object", {"mass_kg", "com"});
    r.platform_mass_kg = c.at_least(platform["mass_kg"], "platform.mass_kg", 0.0);
    r.platform_com = c.point(platform["com"], "platform.com");

    if (doc.contains("wrench")) {
        auto w = c.numbers(doc["wrench"], "wrench", 6, std::numeric_limits<double>::max(), "");
        for (int k = 0; k < 6; k++) {
            r.wrench[k] = w[k];
        }
    }

    const Json &frame = doc["frame"];
    c.object(frame, "frame", "a frame object", {"min", "max"});
    r.frame.min = c.point(frame["min"], "frame.min");
    r.frame.max = c.point(frame["max"], "frame.max");
    for (int k = 0; k < 3; k++) {
        if (!(r.frame.max[k] > r.frame.min[k])) {
            const std::string p = "frame.max[" + std::to_string(k) + "]";
            c.expected(
                p, "a number > frame.min[" + std::to_string(k) + "] = " + fmt_bound(r.frame.min[k]),
                frame["max"][k]);
        }
    }

    if (doc.contains("cable_diameter_m")) {
        r.cable_diameter_m = c.at_least(doc["cable_diameter_m"], "cable_diameter_m", 0.0);
    }

    const Json &control = doc["control"];
    c.object(control, "control", "a control object",
             {"rate_hz", "max_cable_speed_mps", "tracking_tolerance_m", "heartbeat_timeout_ms",
              "bus_load_limit"});
    r.control.rate_hz = c.positive(control["rate_hz"], "control.rate_hz");
    r.control.max_cable_speed_mps =
        c.positive(control["max_cable_speed_mps"], "control.max_cable_speed_mps");
    r.control.tracking_tolerance_m =
        c.positive(control["tracking_tolerance_m"], "control.tracking_tolerance_m");
    r.control.heartbeat_timeout_ms =
        c.positive(control["heartbeat_timeout_ms"], "control.heartbeat_timeout_ms");
    const Json &load = control["bus_load_limit"];
    double x = load.is_number() ? load.get<double>() : 0.0;
    if (!(x > 0.0 && x <= 1.0)) {
        c.expected("control.bus_load_limit", "a number in (0, 1]", load);
    }
    r.control.bus_load_limit = x;

    // a force filter shorter than one loop period filters nothing
    const double period_ms = 1000.0 / r.control.rate_hz;
    for (size_t i = 0; i < r.cables.size(); i++) {
        const ForceMonitor &fm = r.cables[i].winch.force_monitor;
        if (fm.given &&
            !(fm.filter_ms >= period_ms && fm.filter_ms <= ENDLESS_IMAGE_FM_MAX_FILTER_MS)) {
            const std::string p = "cables[" + std::to_string(i) + "].winch.force_monitor.filter_ms";
            const Json &f = cables[i]["winch"]["force_monitor"];
            const std::string what =
                "a time constant in [" + fmt_bound(period_ms) +
                ", 1000] ms (one loop period at control.rate_hz = " + fmt_bound(r.control.rate_hz) +
                " up to 1 s)";
            if (!f.contains("filter_ms")) {
                c.fail(p, "expected " + what + ", found the default " +
                              fmt(ENDLESS_IMAGE_FM_DEFAULT_FILTER_MS) + ": give filter_ms");
            }
            c.expected(p, what, f["filter_ms"]);
        }
    }

    // geometry as the core sees it (duplicate cables; everything else was checked above)
    try {
        (void)r.model();
    } catch (const InputError &e) {
        throw InputError(c.source() + ": " + e.what());
    }
    return r;
}

// ---------------------------------------------------------------------------------------
// Writing: canonical layout, objects one field per line, arrays of numbers on one line

void need_finite(double v, const std::string &path)
{
    if (!std::isfinite(v)) {
        const char *found = std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
        throw InputError(path + ": expected a finite number, found " + found);
    }
}

Json vec(const double *v, int n, const std::string &path)
{
    Json a = Json::array();
    for (int k = 0; k < n; k++) {
        need_finite(v[k], path + "[" + std::to_string(k) + "]");
        a.push_back(v[k]);
    }
    return a;
}

Json num(double v, const std::string &path)
{
    need_finite(v, path);
    return Json(v);
}

Json brake_to_json(const Brake &b)
{
    Json j = Json::object();
    j["mode"] = k_brake_modes[static_cast<int>(b.mode)];
    j["engage_ms"] = b.engage_ms;
    j["release_ms"] = b.release_ms;
    return j;
}

Json force_monitor_to_json(const ForceMonitor &fm, const std::string &path)
{
    Json j = Json::object();
    j["slack_margin_n"] = num(fm.slack_margin_n, path + ".slack_margin_n");
    j["overload_margin_n"] = num(fm.overload_margin_n, path + ".overload_margin_n");
    j["filter_ms"] = num(fm.filter_ms, path + ".filter_ms");
    return j;
}

Json to_json(const Robot &r)
{
    Json doc = Json::object();
    doc["name"] = r.name;
    Json cables = Json::array();
    for (size_t i = 0; i < r.cables.size(); i++) {
        const Cable &c = r.cables[i];
        const std::string p = "cables[" + std::to_string(i) + "]";
        Json jc = Json::object();
        jc["base"] = vec(c.base.data(), 3, p + ".base");
        jc["platform"] = vec(c.platform.data(), 3, p + ".platform");
        jc["f_min"] = num(c.f_min, p + ".f_min");
        jc["f_max"] = num(c.f_max, p + ".f_max");
        const Winch &w = c.winch;
        Json jw = Json::object();
        jw["bus"] = w.bus;
        jw["node"] = w.node;
        jw["drum_radius_m"] = num(w.drum_radius_m, p + ".winch.drum_radius_m");
        jw["gear_ratio"] = num(w.gear_ratio, p + ".winch.gear_ratio");
        jw["encoder_counts_per_rev"] = w.encoder_counts_per_rev;
        jw["rated_torque_nm"] = num(w.rated_torque_nm, p + ".winch.rated_torque_nm");
        jw["max_speed_mps"] = num(w.max_speed_mps, p + ".winch.max_speed_mps");
        jw["max_accel_mps2"] = num(w.max_accel_mps2, p + ".winch.max_accel_mps2");
        if (!w.drive.is_default()) {
            jw["drive"] = drive_to_json(w.drive);
        }
        if (!w.brake.is_default()) {
            jw["brake"] = brake_to_json(w.brake);
        }
        if (w.force_monitor.given) {
            jw["force_monitor"] =
                force_monitor_to_json(w.force_monitor, p + ".winch.force_monitor");
        }
        jc["winch"] = jw;
        if (c.pulley) {
            Json jp = Json::object();
            jp["axis"] = vec(c.pulley_axis.data(), 3, p + ".pulley.axis");
            jp["radius_m"] = num(c.pulley_radius_m, p + ".pulley.radius_m");
            jc["pulley"] = jp;
        }
        if (c.ea_n > 0.0) {
            jc["ea_n"] = num(c.ea_n, p + ".ea_n");
        }
        if (c.mass_per_m_kg > 0.0) {
            jc["mass_per_m_kg"] = num(c.mass_per_m_kg, p + ".mass_per_m_kg");
        }
        cables.push_back(jc);
    }
    doc["cables"] = cables;
    Json platform = Json::object();
    platform["mass_kg"] = num(r.platform_mass_kg, "platform.mass_kg");
    platform["com"] = vec(r.platform_com.data(), 3, "platform.com");
    doc["platform"] = platform;
    doc["wrench"] = vec(r.wrench.data(), 6, "wrench");
    Json frame = Json::object();
    frame["min"] = vec(r.frame.min.data(), 3, "frame.min");
    frame["max"] = vec(r.frame.max.data(), 3, "frame.max");
    doc["frame"] = frame;
    doc["cable_diameter_m"] = num(r.cable_diameter_m, "cable_diameter_m");
    Json buses = Json::array();
    for (const auto &b : r.buses) {
        Json jb = Json::object();
        jb["name"] = b.name;
        jb["bitrate"] = b.bitrate;
        jb["fd"] = b.fd;
        if (b.fd_data_bitrate != 0) {
            jb["fd_data_bitrate"] = b.fd_data_bitrate;
        }
        buses.push_back(jb);
    }
    doc["buses"] = buses;
    Json control = Json::object();
    control["rate_hz"] = num(r.control.rate_hz, "control.rate_hz");
    control["max_cable_speed_mps"] =
        num(r.control.max_cable_speed_mps, "control.max_cable_speed_mps");
    control["tracking_tolerance_m"] =
        num(r.control.tracking_tolerance_m, "control.tracking_tolerance_m");
    control["heartbeat_timeout_ms"] =
        num(r.control.heartbeat_timeout_ms, "control.heartbeat_timeout_ms");
    control["bus_load_limit"] = num(r.control.bus_load_limit, "control.bus_load_limit");
    doc["control"] = control;
    return doc;
}

void print(const Json &v, int indent, std::string &out)
{
    const std::string pad(static_cast<size_t>(indent) + 2, ' ');
    if (v.is_object() && !v.empty()) {
        out += "{\n";
        size_t n = 0;
        for (const auto &item : v.items()) {
            out += pad + Json(item.key()).dump() + ": ";
            print(item.value(), indent + 2, out);
            out += ++n < v.size() ? ",\n" : "\n";
        }
        out += std::string(static_cast<size_t>(indent), ' ') + "}";
    } else if (v.is_array() && !v.empty() && (v[0].is_object() || v[0].is_array())) {
        out += "[\n";
        for (size_t k = 0; k < v.size(); k++) {
            out += pad;
            print(v[k], indent + 2, out);
            out += k + 1 < v.size() ? ",\n" : "\n";
        }
        out += std::string(static_cast<size_t>(indent), ' ') + "]";
    } else if (v.is_array()) {
        out += "[";
        for (size_t k = 0; k < v.size(); k++) {
            out += (k > 0 ? ", " : "") + v[k].dump();
        }
        out += "]";
    } else {
        out += v.dump();
    }
}

std::string serialise(const Robot &robot, const std::string &source)
{
    try {
        std::string out;
        print(to_json(robot), 0, out);
        out += "\n";
        return out;
    } catch (const nlohmann::json::type_error &) { // invalid UTF-8 in a name
        throw InputError(source + ": name, buses[].name: expected valid UTF-8 strings");
    } catch (const InputError &e) {
        throw InputError(source + ": " + e.what());
    }
}

} // namespace

Robot parse_robot(const std::string &json_text, const std::string &source)
{
    Json doc;
    Builder builder(doc);
    if (!Json::sax_parse(json_text, &builder, Json::input_format_t::json, true, false)) {
        throw InputError(source + ": " + builder.message(json_text));
    }
    return convert(Checker(source), doc);
}

Robot load_robot(const std::string &path)
{
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    std::string text;
    char buf[65536];
    for (;;) {
        ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0) {
            int e = errno;
            ::close(fd);
            throw InputError(path + ": cannot read: " + std::strerror(e));
        }
        if (n == 0) {
            break;
        }
        text.append(buf, static_cast<size_t>(n));
        if (text.size() > k_max_file_bytes) {
            ::close(fd);
            throw InputError(path + ": cannot read: larger than " +
                             std::to_string(k_max_file_bytes >> 20) +
                             " MiB, not a robot description");
        }
    }
    ::close(fd);
    return parse_robot(text, path);
}

bool DriveProfile::is_default() const
{
    const DriveProfile d;
    return check_identity == d.check_identity && vendor_id == d.vendor_id &&
           product_code == d.product_code && check_revision == d.check_revision &&
           revision == d.revision && check_serial == d.check_serial && serial == d.serial &&
           reverse_position == d.reverse_position && reverse_torque == d.reverse_torque &&
           rpdo_type == d.rpdo_type && tpdo_type == d.tpdo_type && home_cnt == d.home_cnt &&
           sdo == d.sdo;
}

void check_robot_name(const std::string &name, const std::string &what)
{
    bool ok = !name.empty() && name.size() <= 31;
    for (char ch : name) {
        ok = ok && ch >= 0x20 && ch <= 0x7e;
    }
    if (!ok) {
        throw InputError(what + ": expected 1 to 31 printable ASCII characters, found '" +
                         short_value(name) + "' (" + std::to_string(name.size()) + " bytes)");
    }
}

std::string robot_to_json(const Robot &robot)
{
    const std::string source = "robot '" + robot.name + "'";
    std::string text = serialise(robot, source);
    // what we write must load: check it the way a reader will
    (void)parse_robot(text, source);
    return text;
}

void save_robot(const Robot &robot, const std::string &path)
{
    std::string text = serialise(robot, path);
    (void)parse_robot(text, path);
    write_file_atomic(path, text);
}

} // namespace endless
