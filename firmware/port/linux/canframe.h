/* Linux SocketCAN frames <-> the protocol library's endless_can_frame_t (canopen.h), part of
 * the SocketCAN adapter (socketcan.h states the rules). Pure; control loop. */
#ifndef ENDLESS_PORT_CANFRAME_H
#define ENDLESS_PORT_CANFRAME_H

#include <linux/can.h>

#include "endless/protocol/canopen.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A received frame (fd = 1: it came as a CAN FD frame) into the core's form: error frames get
 * ENDLESS_CAN_FLAG_ERR with id = the error class bits (can_id & CAN_ERR_MASK) and their 8 data
 * bytes; remote frames ENDLESS_CAN_FLAG_RTR; FD frames ENDLESS_CAN_FLAG_FD (and _BRS).
 * ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (an extended-format data frame, which endless never
 * uses, or a length beyond the frame type: *out untouched). */
endless_status_t endless_port_frame_from_linux(const struct canfd_frame *in, int fd,
                                               endless_can_frame_t *out);

/* A frame into a Linux frame to send; *fd = 1 when it must go as a CAN FD frame. An error
 * frame (ENDLESS_CAN_FLAG_ERR, classic, id = error class bits) goes out as CAN_ERR_FLAG | id:
 * the drive simulator injects them (vcan passes them; a real controller refuses them from
 * user space); the firmware never makes one. ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (id beyond
 * 11 bits or the error class bits, length beyond the frame type, an FD error or remote
 * frame). */
endless_status_t endless_port_frame_to_linux(const endless_can_frame_t *in, struct canfd_frame *out,
                                             int *fd);

#ifdef __cplusplus
}
#endif

#endif
