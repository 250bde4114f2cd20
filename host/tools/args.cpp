#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <unistd.h>

#include "cli.hpp"
#include "endless/host/error.hpp"

namespace endless::cli
{

static bool contains(const std::vector<std::string> &v, const std::string &s)
{
    return std::find(v.begin(), v.end(), s) != v.end();
}

Args::Args(const std::vector<std::string> &argv, const std::vector<std::string> &valued,
           const std::vector<std::string> &flags)
{
    for (size_t i = 0; i < argv.size(); i++) {
        const std::string &a = argv[i];
        if (a.size() > 2 && a.compare(0, 2, "--") == 0) {
            std::string name = a.substr(2);
            std::string value;
            bool has_value = false;
            size_t eq = name.find('=');
            if (eq != std::string::npos) {
                value = name.substr(eq + 1);
                name = name.substr(0, eq);
                has_value = true;
            }
            if (contains(flags, name)) {
                if (has_value) {
                    throw InputError("--" + name + " takes no value");
                }
                if (flags_.count(name) != 0) {
                    throw InputError("--" + name + " given twice");
                }
                flags_[name] = true;
            } else if (contains(valued, name)) {
                if (!has_value) {
                    if (i + 1 >= argv.size()) {
                        throw InputError("--" + name + " needs a value");
                    }
                    const std::string &next = argv[i + 1];
                    if (next.size() > 2 && next.compare(0, 2, "--") == 0) {
                        throw InputError("--" + name + " needs a value, found the option " +
                                         short_value(next) + " (an empty value: --" + name + "=)");
                    }
                    value = argv[++i];
                }
                if (values_.count(name) != 0) {
                    throw InputError("--" + name + " given twice");
                }
                values_[name] = value;
            } else {
                throw InputError("unknown option --" + name + " (see --help)");
            }
        } else if (a == "-o") {
            if (i + 1 >= argv.size()) {
                throw InputError("-o needs a value");
            }
            if (!contains(valued, "output")) {
                throw InputError("unknown option -o (see --help)");
            }
            if (values_.count("output") != 0) {
                throw InputError("-o given twice");
            }
            values_["output"] = argv[++i];
        } else if (a == "-h") {
            flags_["help"] = true;
        } else if (a.size() > 1 && a[0] == '-' &&
                   !(std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.')) {
            throw InputError("unknown option " + a + " (see --help)");
        } else {
            pos_.push_back(a);
        }
    }
}

bool Args::flag(const std::string &name) const
{
    return flags_.count(name) != 0;
}

std::optional<std::string> Args::get(const std::string &name) const
{
    auto it = values_.find(name);
    if (it == values_.end()) {
        return std::nullopt;
    }
    return it->second;
}

std::string Args::get_or(const std::string &name, const std::string &fallback) const
{
    auto v = get(name);
    return v ? *v : fallback;
}

double Args::number(const std::string &name, double fallback) const
{
    auto v = get(name);
    return v ? parse_number(*v, "--" + name) : fallback;
}

int Args::integer(const std::string &name, int fallback) const
{
    auto v = get(name);
    if (!v) {
        return fallback;
    }
    errno = 0;
    char *end = nullptr;
    long long n = std::strtoll(v->c_str(), &end, 10);
    if (v->empty() || *end != '\0') {
        throw InputError("--" + name + ": expected an integer, found '" + short_value(*v) + "'");
    }
    if (errno == ERANGE || n < -1000000000LL || n > 1000000000LL) {
        throw InputError("--" + name + ": " + short_value(*v) +
                         " is out of range (an integer of at most 1e9 in magnitude)");
    }
    return static_cast<int>(n);
}

void Args::require_positionals(size_t n, const std::string &what) const
{
    if (pos_.size() != n) {
        std::ostringstream s;
        s << "expected " << what << ", got " << pos_.size() << " positional argument"
          << (pos_.size() == 1 ? "" : "s");
        throw InputError(s.str());
    }
}

std::vector<double> parse_list(const std::string &text, size_t n, const std::string &option)
{
    std::vector<double> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        out.push_back(parse_number(item, option));
    }
    if (out.size() != n || (!text.empty() && text.back() == ',')) {
        std::ostringstream s;
        s << option << ": expected " << n << " comma-separated numbers, found '" << text << "'";
        throw InputError(s.str());
    }
    return out;
}

bool progress_wanted(const Args &args)
{
    return !args.flag("quiet");
}

} // namespace endless::cli
