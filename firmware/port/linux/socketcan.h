/* The one Linux SocketCAN adapter of endless: raw sockets, one non-blocking socket per bus,
 * used by endless-fw (the master) and by `endless winchsim` (the drives). Linux only; it
 * depends on the protocol library's frame type (canframe.h), never on the firmware core.
 *
 * The rules, the same for both:
 *   - only standard-format (11-bit) data frames and error frames reach the caller: the
 *     kernel filters drop extended-format and remote frames (endless uses none), and
 *     endless_port_frame_from_linux refuses an extended one that got through anyway;
 *   - every error frame is received (CAN_RAW_ERR_FILTER = CAN_ERR_MASK);
 *   - CAN FD is decided by the interface: CAN_RAW_FD_FRAMES is enabled when its MTU is
 *     CANFD_MTU, and a frame is FD when it arrives with CANFD_MTU bytes;
 *   - the master's filters pass exactly what it consumes from the drives of the bus (TPDO1
 *     0x180+node, EMCY 0x080+node, SDO response 0x580+node, heartbeat 0x700+node); the drive
 *     simulator opens without a node list and receives every standard data frame.
 * A send refused because the queue is full (ENOBUFS, or EAGAIN from the non-blocking socket)
 * is counted and reported as ENDLESS_E_BUS with *again = 1: the caller keeps the frame and
 * retries next cycle (endless_txq.h); it never blocks and never aborts.
 * Start-up (open, close) and control loop (send, recv: one system call each, no allocation). */
#ifndef ENDLESS_PORT_SOCKETCAN_H
#define ENDLESS_PORT_SOCKETCAN_H

#include <stddef.h>
#include <stdint.h>

#include <linux/can.h>
#include <net/if.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Four functions of a drive the master receives: TPDO1, EMCY, SDO response, heartbeat. */
#define ENDLESS_SOCKETCAN_IDS_PER_NODE 4
#define ENDLESS_SOCKETCAN_MAX_NODES 127
#define ENDLESS_SOCKETCAN_MAX_FILTERS (ENDLESS_SOCKETCAN_IDS_PER_NODE * ENDLESS_SOCKETCAN_MAX_NODES)

/* Counters since open (all buses are summed into the telemetry). */
typedef struct {
    uint64_t tx_frames;  /* frames the kernel accepted */
    uint64_t tx_enobufs; /* sends refused with ENOBUFS or EAGAIN (queue full) */
    uint64_t tx_errors;  /* other send failures (ENETDOWN, EMSGSIZE, ...) */
    uint64_t rx_frames;  /* data frames received (error frames not included) */
    uint64_t rx_errors;  /* error frames received */
    uint64_t rx_bad;     /* reads of an unexpected size or frames with a bad length */
    uint32_t last_errno; /* errno of the last failed send or receive, 0 if none */
} endless_socketcan_stats_t;

typedef struct {
    int fd; /* -1 when closed */
    int ifindex;
    char name[IFNAMSIZ];
    int mtu;           /* CAN_MTU (16) or CANFD_MTU (72) */
    uint8_t fd_frames; /* 1: CAN_RAW_FD_FRAMES enabled (MTU is CANFD_MTU) */
    uint8_t stamps;    /* 1: SO_TIMESTAMPNS enabled (receive times) */
    endless_socketcan_stats_t stats;
} endless_socketcan_t;

/* What an error frame says about the controller (CAN_ERR_* of linux/can/error.h). */
typedef enum {
    ENDLESS_SOCKETCAN_ERR_NONE = 0, /* not an error frame */
    ENDLESS_SOCKETCAN_ERR_OTHER,    /* protocol, transceiver, lost arbitration, no ACK, ... */
    ENDLESS_SOCKETCAN_ERR_WARNING,  /* controller reached the error warning level */
    ENDLESS_SOCKETCAN_ERR_PASSIVE,  /* controller is error passive (RX or TX) */
    ENDLESS_SOCKETCAN_ERR_BUSOFF    /* bus off */
} endless_socketcan_err_t;

/* Fill filters[] (capacity cap) with the receive filters for the drive node ids nodes[0..n-1]
 * (1..127 each): 4 per node, in the order TPDO1, EMCY, SDO response, heartbeat.
 * *count = the number written. Pure; start-up or tests.
 * ENDLESS_E_ARG: NULL pointer, n = 0 or n > 127, cap < 4 n; ENDLESS_E_RANGE: a node id
 * outside 1..127 (*count = 0 in both cases). */
endless_status_t endless_socketcan_filters(const uint8_t *nodes, size_t n,
                                           struct can_filter *filters, size_t cap, size_t *count);

/* Open a raw CAN socket on interface ifname (e.g. "vcan0") for the drives nodes[0..n-1]
 * (the master), or with nodes = NULL and n = 0 for every standard data frame of the bus (the
 * drive simulator): non-blocking, close-on-exec, the filters above, all error frames, CAN FD
 * frames when the interface MTU is CANFD_MTU. want_fd = 1 (the bus is CAN FD in the robot image) on
 * a classic interface is refused. Start-up. ENDLESS_E_ARG (NULL, empty or too long name, bad node
 * list), ENDLESS_E_RANGE (node id), ENDLESS_E_BUS (no such interface, not a CAN interface,
 * socket/bind/setsockopt failed, or want_fd on a classic interface: errno_out (may be NULL) holds
 * the errno, or 0 for the last case). On failure s->fd = -1 and nothing is left open. */
endless_status_t endless_socketcan_open(endless_socketcan_t *s, const char *ifname,
                                        const uint8_t *nodes, size_t n, int want_fd,
                                        int *errno_out);

/* Send one frame. fd = 0: classic frame (len <= 8), fd = 1: CAN FD frame (len a valid FD
 * length <= 64, socket opened with FD frames). Control loop; never blocks.
 * ENDLESS_OK (counted in tx_frames); ENDLESS_E_BUS with *again = 1 when the queue is full
 * (ENOBUFS/EAGAIN, counted in tx_enobufs: retry next cycle), *again = 0 for other send
 * errors (tx_errors); ENDLESS_E_ARG (NULL, closed socket, bad length, FD on a classic socket). */
endless_status_t endless_socketcan_send(endless_socketcan_t *s, const struct canfd_frame *frame,
                                        int fd, int *again);

/* Receive one frame if one is waiting. *got = 1 with *frame filled and *fd = 1 for a CAN FD
 * frame; *got = 0 when none is waiting (ENDLESS_OK). Error frames (can_id & CAN_ERR_FLAG) are
 * returned like data frames and counted in rx_errors. Control loop; never blocks.
 * ENDLESS_E_ARG (NULL or closed), ENDLESS_E_BUS (read failed other than EAGAIN, or a frame of
 * a bad size: counted in rx_bad, *got = 0). */
endless_status_t endless_socketcan_recv(endless_socketcan_t *s, struct canfd_frame *frame, int *fd,
                                        int *got);

/* The same, and *rx_realtime_ns (may be NULL) = the kernel's receive time of the frame
 * (SO_TIMESTAMPNS, CLOCK_REALTIME [ns]), 0 when the socket has no stamps (s->stamps = 0) or
 * nothing was received. Control loop; never blocks. */
endless_status_t endless_socketcan_recv_at(endless_socketcan_t *s, struct canfd_frame *frame,
                                           int *fd, int *got, int64_t *rx_realtime_ns);

/* Classify a received frame: NONE for data frames, else the worst condition an error frame
 * reports (bus off > passive > warning > other). Pure; control loop. */
endless_socketcan_err_t endless_socketcan_error_kind(const struct canfd_frame *frame);

/* Short name of an error kind ("bus-off", "error-passive", ...); never NULL. */
const char *endless_socketcan_err_str(endless_socketcan_err_t kind);

/* Ask the CAN controller of interface index ifindex for a restart after bus-off (rtnetlink
 * RTM_NEWLINK, kind "can", IFLA_CAN_RESTART; what `ip link set DEV type can restart` does).
 * The kernel answers at once (the acknowledgement is read without waiting). Returns
 * ENDLESS_OK (restart accepted: CAN_ERR_RESTARTED follows when the bus is back),
 * ENDLESS_E_BUS with *errno_out (may be NULL): the kernel's refusal, e.g. EOPNOTSUPP on vcan
 * (no controller), EPERM without CAP_NET_ADMIN, EINVAL when the controller restarts by itself
 * (restart-ms set), EBUSY when it is not bus-off. Rare (once per bus-off); a few system calls. */
endless_status_t endless_socketcan_restart(int ifindex, int *errno_out);

/* Close the socket (idempotent; s->fd = -1). Start-up or shutdown. */
void endless_socketcan_close(endless_socketcan_t *s);

#ifdef __cplusplus
}
#endif

#endif
