// The one exception type used inside libgran. The C ABI layer turns it into a
// gran_status plus message; nothing else may escape a public call.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "gran.h"

namespace gran {

class Error : public std::runtime_error {
public:
    Error(gran_status status, const std::string &message)
        : std::runtime_error(message), status_(status) {}
    gran_status status() const { return status_; }

private:
    gran_status status_;
};

[[noreturn]] inline void fail(gran_status status, const std::string &message) {
    throw Error(status, message);
}

// A double as it would be typed back in: shortest round-tripping form.
inline std::string num(double value) {
    char buf[32];
    for (int digits = 6; digits <= 17; ++digits) {
        std::snprintf(buf, sizeof buf, "%.*g", digits, value);
        if (std::strtod(buf, nullptr) == value) break;
    }
    return buf;
}

} // namespace gran
