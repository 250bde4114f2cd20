/* SocketCAN raw sockets (socketcan.h). */
#define _GNU_SOURCE
#include "socketcan.h"

#include <errno.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can/error.h>
#include <linux/can/netlink.h>
#include <linux/can/raw.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>

/* CANopen function codes (COB-ID = function + node) the master receives from a drive. */
static const canid_t rx_functions[ENDLESS_SOCKETCAN_IDS_PER_NODE] = {0x180u, 0x080u, 0x580u,
                                                                     0x700u};

endless_status_t endless_socketcan_filters(const uint8_t *nodes, size_t n,
                                           struct can_filter *filters, size_t cap, size_t *count)
{
    if (count != NULL) {
        *count = 0;
    }
    if (nodes == NULL || filters == NULL || count == NULL || n == 0 ||
        n > ENDLESS_SOCKETCAN_MAX_NODES || cap < ENDLESS_SOCKETCAN_IDS_PER_NODE * n) {
        return ENDLESS_E_ARG;
    }
    for (size_t i = 0; i < n; ++i) {
        if (nodes[i] < 1u || nodes[i] > 127u) {
            return ENDLESS_E_RANGE;
        }
    }
    size_t k = 0;
    for (size_t i = 0; i < n; ++i) {
        for (size_t f = 0; f < ENDLESS_SOCKETCAN_IDS_PER_NODE; ++f) {
            filters[k].can_id = rx_functions[f] + nodes[i];
            /* the flags in the mask make extended-format and remote frames miss the filter */
            filters[k].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
            ++k;
        }
    }
    *count = k;
    return ENDLESS_OK;
}

static endless_status_t fail(endless_socketcan_t *s, int *errno_out, int e)
{
    if (s->fd >= 0) {
        (void)close(s->fd);
    }
    s->fd = -1;
    if (errno_out != NULL) {
        *errno_out = e;
    }
    return ENDLESS_E_BUS;
}

endless_status_t endless_socketcan_open(endless_socketcan_t *s, const char *ifname,
                                        const uint8_t *nodes, size_t n, int want_fd, int *errno_out)
{
    if (errno_out != NULL) {
        *errno_out = 0;
    }
    if (s == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(s, 0, sizeof *s);
    s->fd = -1;
    if (ifname == NULL || ifname[0] == '\0' || strlen(ifname) >= IFNAMSIZ) {
        return ENDLESS_E_ARG;
    }
    struct can_filter filters[ENDLESS_SOCKETCAN_MAX_FILTERS];
    size_t n_filters = 0;
    if (nodes == NULL && n == 0) {
        /* every id; the flags in the mask keep extended-format and remote frames out */
        filters[0].can_id = 0;
        filters[0].can_mask = CAN_EFF_FLAG | CAN_RTR_FLAG;
        n_filters = 1;
    } else {
        endless_status_t st =
            endless_socketcan_filters(nodes, n, filters, ENDLESS_SOCKETCAN_MAX_FILTERS, &n_filters);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    memcpy(s->name, ifname, strlen(ifname) + 1u);

    s->fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (s->fd < 0) {
        return fail(s, errno_out, errno);
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, s->name, sizeof s->name);
    if (ioctl(s->fd, SIOCGIFINDEX, &ifr) < 0) {
        return fail(s, errno_out, errno);
    }
    s->ifindex = ifr.ifr_ifindex;
    if (ioctl(s->fd, SIOCGIFMTU, &ifr) < 0) {
        return fail(s, errno_out, errno);
    }
    s->mtu = ifr.ifr_mtu;
    if (s->mtu != (int)CAN_MTU && s->mtu != (int)CANFD_MTU) {
        return fail(s, errno_out, EPROTOTYPE); /* not a CAN interface (or CAN XL) */
    }
    if (s->mtu == (int)CANFD_MTU) {
        int on = 1;
        if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0) {
            return fail(s, errno_out, errno);
        }
        s->fd_frames = 1;
    } else if (want_fd) {
        return fail(s, errno_out, 0);
    }
    if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters,
                   (socklen_t)(n_filters * sizeof filters[0])) < 0) {
        return fail(s, errno_out, errno);
    }
    {
        /* the kernel's receive time of every frame (CLOCK_REALTIME), for
         * endless_socketcan_recv_at; a socket without it still works (no stamps) */
        int on = 1;
        s->stamps = (setsockopt(s->fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) == 0) ? 1 : 0;
    }
    can_err_mask_t err_mask = CAN_ERR_MASK;
    if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        return fail(s, errno_out, errno);
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = s->ifindex;
    if (bind(s->fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        return fail(s, errno_out, errno);
    }
    return ENDLESS_OK;
}

static int fd_len_valid(uint8_t len)
{
    switch (len) {
    case 12:
    case 16:
    case 20:
    case 24:
    case 32:
    case 48:
    case 64: return 1;
    default: return len <= 8u;
    }
}

endless_status_t endless_socketcan_send(endless_socketcan_t *s, const struct canfd_frame *frame,
                                        int fd, int *again)
{
    if (again != NULL) {
        *again = 0;
    }
    if (s == NULL || frame == NULL || again == NULL || s->fd < 0) {
        return ENDLESS_E_ARG;
    }
    size_t size;
    if (fd) {
        if (!s->fd_frames || !fd_len_valid(frame->len)) {
            return ENDLESS_E_ARG;
        }
        size = CANFD_MTU;
    } else {
        if (frame->len > CAN_MAX_DLEN) {
            return ENDLESS_E_ARG;
        }
        size = CAN_MTU; /* struct can_frame is a prefix of struct canfd_frame */
    }
    ssize_t w = send(s->fd, frame, size, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (w == (ssize_t)size) {
        ++s->stats.tx_frames;
        return ENDLESS_OK;
    }
    int e = (w < 0) ? errno : EIO;
    s->stats.last_errno = (uint32_t)e;
    if (e == ENOBUFS || e == EAGAIN || e == EWOULDBLOCK) {
        ++s->stats.tx_enobufs;
        *again = 1;
    } else {
        ++s->stats.tx_errors;
    }
    return ENDLESS_E_BUS;
}

endless_status_t endless_socketcan_recv(endless_socketcan_t *s, struct canfd_frame *frame, int *fd,
                                        int *got)
{
    return endless_socketcan_recv_at(s, frame, fd, got, NULL);
}

endless_status_t endless_socketcan_recv_at(endless_socketcan_t *s, struct canfd_frame *frame,
                                           int *fd, int *got, int64_t *rx_realtime_ns)
{
    if (got != NULL) {
        *got = 0;
    }
    if (rx_realtime_ns != NULL) {
        *rx_realtime_ns = 0;
    }
    if (s == NULL || frame == NULL || fd == NULL || got == NULL || s->fd < 0) {
        return ENDLESS_E_ARG;
    }
    struct iovec iov = {frame, sizeof *frame};
    union {
        struct cmsghdr align;
        char buf[CMSG_SPACE(sizeof(struct timespec))];
    } ctl;
    struct msghdr mh;
    memset(&mh, 0, sizeof mh);
    mh.msg_iov = &iov;
    mh.msg_iovlen = 1;
    mh.msg_control = ctl.buf;
    mh.msg_controllen = sizeof ctl.buf;
    ssize_t r = recvmsg(s->fd, &mh, MSG_DONTWAIT);
    if (r >= 0 && rx_realtime_ns != NULL) {
        for (struct cmsghdr *c = CMSG_FIRSTHDR(&mh); c != NULL; c = CMSG_NXTHDR(&mh, c)) {
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS &&
                c->cmsg_len >= CMSG_LEN(sizeof(struct timespec))) {
                struct timespec ts;
                memcpy(&ts, CMSG_DATA(c), sizeof ts);
                *rx_realtime_ns = (int64_t)ts.tv_sec * 1000000000 + (int64_t)ts.tv_nsec;
            }
        }
    }
    if (r < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
            return ENDLESS_OK;
        }
        s->stats.last_errno = (uint32_t)errno;
        ++s->stats.rx_bad;
        return ENDLESS_E_BUS;
    }
    if (r == (ssize_t)CAN_MTU) {
        *fd = 0;
        if (frame->len > CAN_MAX_DLEN) {
            ++s->stats.rx_bad;
            return ENDLESS_E_BUS;
        }
    } else if (r == (ssize_t)CANFD_MTU) {
        *fd = 1;
        if (!fd_len_valid(frame->len)) {
            ++s->stats.rx_bad;
            return ENDLESS_E_BUS;
        }
    } else {
        ++s->stats.rx_bad;
        return ENDLESS_E_BUS;
    }
    if (frame->can_id & CAN_ERR_FLAG) {
        ++s->stats.rx_errors;
    } else {
        ++s->stats.rx_frames;
    }
    *got = 1;
    return ENDLESS_OK;
}

endless_socketcan_err_t endless_socketcan_error_kind(const struct canfd_frame *frame)
{
    if (frame == NULL || !(frame->can_id & CAN_ERR_FLAG)) {
        return ENDLESS_SOCKETCAN_ERR_NONE;
    }
    canid_t cls = frame->can_id & CAN_ERR_MASK;
    if (cls & CAN_ERR_BUSOFF) {
        return ENDLESS_SOCKETCAN_ERR_BUSOFF;
    }
    if (cls & CAN_ERR_CRTL) {
        uint8_t c = frame->data[1];
        if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
            return ENDLESS_SOCKETCAN_ERR_PASSIVE;
        }
        if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
            return ENDLESS_SOCKETCAN_ERR_WARNING;
        }
    }
    return ENDLESS_SOCKETCAN_ERR_OTHER;
}

const char *endless_socketcan_err_str(endless_socketcan_err_t kind)
{
    switch (kind) {
    case ENDLESS_SOCKETCAN_ERR_NONE: return "no error";
    case ENDLESS_SOCKETCAN_ERR_OTHER: return "bus error";
    case ENDLESS_SOCKETCAN_ERR_WARNING: return "error-warning";
    case ENDLESS_SOCKETCAN_ERR_PASSIVE: return "error-passive";
    case ENDLESS_SOCKETCAN_ERR_BUSOFF: return "bus-off";
    default: return "unknown error kind";
    }
}

void endless_socketcan_close(endless_socketcan_t *s)
{
    if (s != NULL && s->fd >= 0) {
        (void)close(s->fd);
        s->fd = -1;
    }
}

/* ---- controller restart (rtnetlink) ---- */

static struct rtattr *rta_put(struct nlmsghdr *n, size_t cap, unsigned short type, const void *data,
                              size_t len)
{
    const size_t at = NLMSG_ALIGN(n->nlmsg_len);
    if (at + RTA_SPACE(len) > cap) {
        return NULL;
    }
    struct rtattr *a = (struct rtattr *)((char *)n + at);
    a->rta_type = type;
    a->rta_len = (unsigned short)RTA_LENGTH(len);
    if (len > 0u) {
        memcpy(RTA_DATA(a), data, len);
    }
    n->nlmsg_len = (uint32_t)(at + RTA_SPACE(len));
    return a;
}

/* a nest ends where the message ends */
static void rta_end(struct nlmsghdr *n, struct rtattr *nest)
{
    nest->rta_len = (unsigned short)((char *)n + n->nlmsg_len - (char *)nest);
}

endless_status_t endless_socketcan_restart(int ifindex, int *errno_out)
{
    if (errno_out != NULL) {
        *errno_out = 0;
    }
    if (ifindex <= 0) {
        return ENDLESS_E_ARG;
    }
    union {
        struct nlmsghdr n;
        char buf[256];
    } req;
    memset(&req, 0, sizeof req);
    req.n.nlmsg_len = NLMSG_LENGTH(sizeof(struct ifinfomsg));
    req.n.nlmsg_type = RTM_NEWLINK;
    req.n.nlmsg_flags = NLM_F_REQUEST | NLM_F_ACK;
    req.n.nlmsg_seq = 1;
    struct ifinfomsg *ifi = (struct ifinfomsg *)NLMSG_DATA(&req.n);
    ifi->ifi_family = AF_UNSPEC;
    ifi->ifi_index = ifindex;
    const uint32_t one = 1;
    struct rtattr *info = rta_put(&req.n, sizeof req, IFLA_LINKINFO, NULL, 0);
    struct rtattr *kind = info ? rta_put(&req.n, sizeof req, IFLA_INFO_KIND, "can", 3) : NULL;
    struct rtattr *data = kind ? rta_put(&req.n, sizeof req, IFLA_INFO_DATA, NULL, 0) : NULL;
    if (data == NULL || rta_put(&req.n, sizeof req, IFLA_CAN_RESTART, &one, sizeof one) == NULL) {
        return ENDLESS_E_ARG;
    }
    rta_end(&req.n, data);
    rta_end(&req.n, info);
    const int fd = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    int err = 0;
    if (fd < 0) {
        err = errno;
    } else {
        struct sockaddr_nl kernel;
        memset(&kernel, 0, sizeof kernel);
        kernel.nl_family = AF_NETLINK;
        if (sendto(fd, &req, req.n.nlmsg_len, 0, (struct sockaddr *)&kernel, sizeof kernel) < 0) {
            err = errno;
        } else {
            /* the kernel handles the request inside sendto: its answer is queued already */
            char ans[512];
            const ssize_t got = recv(fd, ans, sizeof ans, MSG_DONTWAIT);
            const struct nlmsghdr *a = (const struct nlmsghdr *)ans;
            if (got < 0) {
                err = errno;
            } else if ((size_t)got >= NLMSG_LENGTH(sizeof(struct nlmsgerr)) &&
                       a->nlmsg_type == NLMSG_ERROR) {
                err = -((const struct nlmsgerr *)NLMSG_DATA(a))->error;
            } else {
                err = EPROTO;
            }
        }
        (void)close(fd);
    }
    if (errno_out != NULL) {
        *errno_out = err;
    }
    return err == 0 ? ENDLESS_OK : ENDLESS_E_BUS;
}
