#include "endless/status.h"

const char *endless_status_str(endless_status_t status)
{
    switch (status) {
    case ENDLESS_OK: return "success";
    case ENDLESS_E_ARG: return "invalid argument (NULL pointer or size out of range)";
    case ENDLESS_E_RANGE: return "value out of its allowed range";
    case ENDLESS_E_NONFINITE: return "NaN or infinite value";
    case ENDLESS_E_SINGULAR: return "singular configuration (zero-length cable or rank loss)";
    case ENDLESS_E_INFEASIBLE: return "no force distribution within the cable force limits";
    case ENDLESS_E_OVERFLOW: return "fixed-point overflow";
    case ENDLESS_E_CRC: return "CRC mismatch";
    case ENDLESS_E_VERSION: return "unsupported format version";
    case ENDLESS_E_TIMEOUT: return "timeout";
    case ENDLESS_E_BUS: return "bus error";
    case ENDLESS_E_STATE: return "operation not allowed in the current state";
    case ENDLESS_E_NOSYS: return "operation not provided";
    default: return "unknown status";
    }
}
