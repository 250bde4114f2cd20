/* Human-readable names of the core's enums (format independent). */
#include "endless/forces.h"
#include "endless/model.h"
#include "endless/status.h"

const char *endless_model_field_str(endless_model_field_t field)
{
    switch (field) {
    case ENDLESS_MODEL_FIELD_NONE: return "none";
    case ENDLESS_MODEL_FIELD_COUNT: return "cable count";
    case ENDLESS_MODEL_FIELD_BASE: return "base anchor";
    case ENDLESS_MODEL_FIELD_PLATFORM: return "platform anchor";
    case ENDLESS_MODEL_FIELD_F_MIN: return "f_min";
    case ENDLESS_MODEL_FIELD_F_MAX: return "f_max";
    case ENDLESS_MODEL_FIELD_DUPLICATE: return "duplicate cable";
    case ENDLESS_MODEL_FIELD_PULLEY: return "pulley";
    default: return "unknown field";
    }
}

const char *endless_fd_reason_str(endless_fd_reason_t reason)
{
    switch (reason) {
    case ENDLESS_FD_OK: return "ok";
    case ENDLESS_FD_BOUNDS: return "force outside its bounds";
    case ENDLESS_FD_TOO_FEW: return "fewer than 6 free cables remain";
    case ENDLESS_FD_RANK: return "structure matrix lost rank";
    case ENDLESS_FD_RESIDUAL: return "equilibrium residual above tolerance";
    case ENDLESS_FD_NUMERIC: return "numeric failure";
    case ENDLESS_FD_SEPARATED:
        return "wrench outside the available wrench set (separating direction)";
    case ENDLESS_FD_MAXITER: return "no verdict within the iteration cap";
    default: return "unknown reason";
    }
}
