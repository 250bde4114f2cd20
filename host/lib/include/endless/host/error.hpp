// Errors of the host library: one exception type whose message is the whole line the CLI
// prints ("robots/z12.json: cables[3].f_min: expected a number >= 0, found -1").
#pragma once

#include <stdexcept>
#include <string>

namespace endless {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string &what) : std::runtime_error(what) {}
};

// Bad input (files, options, specs): the CLI exits with code 2.
class InputError : public Error {
public:
    explicit InputError(const std::string &what) : Error(what) {}
};

} // namespace endless
