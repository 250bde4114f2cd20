// Errors of the host library: one exception type whose message is the whole line the CLI
// prints ("robots/z12.json: cables[3].f_min: expected a number >= 0, found -1").
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace endless
{

class Error : public std::runtime_error
{
  public:
    explicit Error(const std::string &what) : std::runtime_error(what) {}
};

// Bad input (files, options, specs): the CLI exits with code 2.
class InputError : public Error
{
  public:
    explicit InputError(const std::string &what) : Error(what) {}
};

// A value as a message shows it: a number with at most 6 significant digits ("1e+300", not
// 300 digits), text cut at 40 bytes with its length, control and non-ASCII bytes as \xNN, so
// that one bad value never makes a message long or breaks its line.
inline std::string short_value(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

inline std::string short_value(const std::string &text)
{
    char *end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (!text.empty() && end == text.c_str() + text.size() && text.size() > 12) {
        return short_value(v);
    }
    std::string out;
    for (size_t k = 0; k < text.size() && k < 40; k++) {
        const unsigned char c = static_cast<unsigned char>(text[k]);
        if (c < 0x20 || c >= 0x7f) {
            char esc[8];
            std::snprintf(esc, sizeof esc, "\\x%02x", c);
            out += esc;
        } else {
            out += static_cast<char>(c);
        }
    }
    if (text.size() > 40) {
        out += "... (" + std::to_string(text.size()) + " bytes)";
    }
    return out;
}

} // namespace endless
