/* Frame conversion (canframe.h). */
#include "canframe.h"

#include <string.h>

endless_status_t endless_port_frame_from_linux(const struct canfd_frame *in, int fd,
                                               endless_can_frame_t *out)
{
    if (in == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t max_len = fd ? (uint8_t)CANFD_MAX_DLEN : (uint8_t)CAN_MAX_DLEN;
    if (in->len > max_len) {
        return ENDLESS_E_RANGE;
    }
    endless_can_frame_t f;
    memset(&f, 0, sizeof f);
    if (in->can_id & CAN_ERR_FLAG) {
        f.id = in->can_id & CAN_ERR_MASK;
        f.flags = ENDLESS_CAN_FLAG_ERR;
    } else if (in->can_id & CAN_EFF_FLAG) {
        return ENDLESS_E_RANGE;
    } else {
        f.id = in->can_id & CAN_SFF_MASK;
        if (in->can_id & CAN_RTR_FLAG) {
            f.flags |= ENDLESS_CAN_FLAG_RTR;
        }
    }
    if (fd) {
        f.flags |= ENDLESS_CAN_FLAG_FD;
        if (in->flags & CANFD_BRS) {
            f.flags |= ENDLESS_CAN_FLAG_BRS;
        }
    }
    f.len = in->len;
    memcpy(f.data, in->data, in->len);
    *out = f;
    return ENDLESS_OK;
}

endless_status_t endless_port_frame_to_linux(const endless_can_frame_t *in, struct canfd_frame *out,
                                             int *fd)
{
    if (in == NULL || out == NULL || fd == NULL) {
        return ENDLESS_E_ARG;
    }
    int is_fd = (in->flags & ENDLESS_CAN_FLAG_FD) != 0;
    if (in->len > (is_fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) {
        return ENDLESS_E_RANGE;
    }
    memset(out, 0, sizeof *out);
    if (in->flags & ENDLESS_CAN_FLAG_ERR) {
        if (is_fd || (in->flags & ENDLESS_CAN_FLAG_RTR) || in->id > CAN_ERR_MASK) {
            return ENDLESS_E_RANGE;
        }
        out->can_id = CAN_ERR_FLAG | in->id;
        out->len = in->len;
        memcpy(out->data, in->data, in->len);
        *fd = 0;
        return ENDLESS_OK;
    }
    if (in->id > CAN_SFF_MASK) {
        return ENDLESS_E_RANGE;
    }
    out->can_id = in->id;
    if (in->flags & ENDLESS_CAN_FLAG_RTR) {
        if (is_fd) {
            return ENDLESS_E_RANGE; /* CAN FD has no remote frames */
        }
        out->can_id |= CAN_RTR_FLAG;
    }
    out->len = in->len;
    if (is_fd && (in->flags & ENDLESS_CAN_FLAG_BRS)) {
        out->flags = CANFD_BRS;
    }
    memcpy(out->data, in->data, in->len);
    *fd = is_fd;
    return ENDLESS_OK;
}
