/* SocketCAN module of endless-fw (firmware/port/linux/socketcan.h) on a real vcan interface.
 *
 *   test_socketcan [IFACE]        (default vcan0; the interface must exist and be up)
 *
 * Opens the port's socket for drives 3 and 5 and a second one for drive 4 on IFACE, plus a
 * plain raw socket playing the drives; checks the receive filters (exactly TPDO1, EMCY, SDO
 * response and heartbeat of the socket's own drives; no SYNC, RPDO, SDO request, extended or
 * remote frames), sending and receiving classic frames byte for byte, error frames (bus-off,
 * error-passive) with their classification, CAN FD when the MTU is CANFD_MTU (refusal of an FD
 * bus on a classic interface otherwise), non-blocking receive, a send burst with a tiny socket
 * buffer (ENOBUFS/EAGAIN are counted, never fatal; the counters add up) and the transmit queue
 * retrying until every frame went out in order, a send on the interface set down (ENETDOWN:
 * counted as an error, not retried; needs root), opening a missing interface, and the
 * controller restart after bus-off refused on vcan (no controller).
 * Prints one line per failed check and a final result line
 *   test_socketcan: PASS|FAIL ...
 * Exit: 0 pass, 1 a check failed, 77 no CAN in this kernel or no such interface (skip). */
#define _GNU_SOURCE
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>

#include "socketcan.h"
#include "txq.h"

static int checks = 0, failures = 0;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        ++checks;                                                                                  \
        if (!(cond)) {                                                                             \
            ++failures;                                                                            \
            printf("test_socketcan: FAIL: %s (line %d)\n", #cond, __LINE__);                       \
        }                                                                                          \
    } while (0)

/* The drives' side: a raw socket without filters (receives everything, error frames too). */
static int open_peer(const char *ifname, int fd_frames)
{
    int s = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (s < 0) {
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        close(s);
        return -1;
    }
    if (fd_frames) {
        int on = 1;
        (void)setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
    }
    can_err_mask_t m = CAN_ERR_MASK;
    (void)setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &m, sizeof m);
    int big = 1 << 20;
    (void)setsockopt(s, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
        close(s);
        return -1;
    }
    return s;
}

static int peer_send(int s, canid_t id, uint8_t len, uint8_t b0)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id;
    f.len = len;
    for (uint8_t i = 0; i < len; ++i) {
        f.data[i] = (uint8_t)(b0 + i);
    }
    return write(s, &f, sizeof f) == (ssize_t)sizeof f;
}

/* Receive on the peer with a timeout; returns the bytes read or 0. */
static ssize_t peer_recv(int s, struct canfd_frame *f, int timeout_ms)
{
    struct pollfd p = {s, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) != 1) {
        return 0;
    }
    ssize_t r = read(s, f, sizeof *f);
    return r > 0 ? r : 0;
}

/* Everything the port's socket has waiting after a short settle time, into ids[]. */
static size_t drain(endless_socketcan_t *s, canid_t *ids, uint8_t *lens, size_t cap)
{
    struct timespec ts = {0, 20 * 1000 * 1000};
    nanosleep(&ts, NULL);
    size_t n = 0;
    for (;;) {
        struct canfd_frame f;
        int fd = 0, got = 0;
        if (endless_socketcan_recv(s, &f, &fd, &got) != ENDLESS_OK || !got) {
            return n;
        }
        if (n < cap) {
            ids[n] = f.can_id;
            lens[n] = f.len;
        }
        ++n;
    }
}

static endless_status_t send_cb(void *ctx, const struct canfd_frame *f, int fd, int *again)
{
    return endless_socketcan_send(ctx, f, fd, again);
}

int main(int argc, char **argv)
{
    const char *ifname = argc > 1 ? argv[1] : "vcan0";
    int probe = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (probe < 0) {
        printf("test_socketcan: SKIP: no CAN in this kernel (socket(PF_CAN): %s)\n",
               strerror(errno));
        return 77;
    }
    close(probe);
    if (if_nametoindex(ifname) == 0) {
        printf("test_socketcan: SKIP: no interface %s (create it: ip link add %s type vcan && ip "
               "link set %s up)\n",
               ifname, ifname, ifname);
        return 77;
    }

    /* ---- open: two port sockets with their drives, and the drives' peer ---- */
    const uint8_t nodes_a[] = {3, 5};
    const uint8_t nodes_c[] = {4};
    endless_socketcan_t a, c;
    int err = 0;
    endless_status_t st = endless_socketcan_open(&a, ifname, nodes_a, 2, 0, &err);
    CHECK(st == ENDLESS_OK);
    if (st != ENDLESS_OK) {
        printf("test_socketcan: FAIL: open %s: %s\n", ifname, strerror(err));
        return 1;
    }
    CHECK(endless_socketcan_open(&c, ifname, nodes_c, 1, 0, &err) == ENDLESS_OK);
    CHECK(a.mtu == (int)CAN_MTU || a.mtu == (int)CANFD_MTU);
    CHECK(a.fd_frames == (a.mtu == (int)CANFD_MTU));
    const int fd_if = a.fd_frames;
    int peer = open_peer(ifname, fd_if);
    CHECK(peer >= 0);
    if (peer < 0) {
        return 1;
    }

    /* ---- non-blocking receive on an empty socket ---- */
    {
        struct canfd_frame f;
        int fd = 0, got = 1;
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        CHECK(endless_socketcan_recv(&a, &f, &fd, &got) == ENDLESS_OK);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        CHECK(got == 0);
        CHECK((t1.tv_sec - t0.tv_sec) * 1000000000L + (t1.tv_nsec - t0.tv_nsec) < 100000000L);
    }

    /* ---- filters ---- */
    const canid_t sent[] = {
        0x183,
        0x185,
        0x184, /* TPDO1 of drives 3, 5 (socket a), 4 (socket c) */
        0x703,
        0x583,
        0x083,
        0x705, /* heartbeat, SDO response, EMCY of drive 3; heartbeat of 5 */
        0x080,
        0x203,
        0x603,
        0x000, /* SYNC, RPDO1, SDO request, NMT: the master's own: none pass */
        0x186,
        0x704,                /* drive 6 (nobody's), heartbeat of 4 (socket c) */
        0x183 | CAN_EFF_FLAG, /* extended format */
        0x183 | CAN_RTR_FLAG, /* remote frame */
    };
    for (size_t i = 0; i < sizeof sent / sizeof sent[0]; ++i) {
        CHECK(peer_send(peer, sent[i], (sent[i] & CAN_RTR_FLAG) ? 0 : 8, (uint8_t)(16 * i)));
    }
    canid_t ids[64];
    uint8_t lens[64];
    size_t n = drain(&a, ids, lens, 64);
    const canid_t want_a[] = {0x183, 0x185, 0x703, 0x583, 0x083, 0x705};
    CHECK(n == sizeof want_a / sizeof want_a[0]);
    for (size_t i = 0; i < n && i < sizeof want_a / sizeof want_a[0]; ++i) {
        CHECK(ids[i] == want_a[i]);
        CHECK(lens[i] == 8);
    }
    n = drain(&c, ids, lens, 64);
    CHECK(n == 2);
    CHECK(n >= 2 && ids[0] == 0x184 && ids[1] == 0x704);
    CHECK(a.stats.rx_frames == 6);
    CHECK(a.stats.rx_errors == 0);

    /* ---- send a classic frame byte for byte ---- */
    {
        struct canfd_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = 0x203;
        f.len = 8;
        const uint8_t payload[8] = {0x0F, 0x00, 0x40, 0xE2, 0x01, 0x00, 0x2C, 0x01};
        memcpy(f.data, payload, 8);
        int again = 1;
        CHECK(endless_socketcan_send(&a, &f, 0, &again) == ENDLESS_OK);
        CHECK(again == 0);
        CHECK(a.stats.tx_frames == 1);
        struct canfd_frame r;
        ssize_t got = peer_recv(peer, &r, 500);
        CHECK(got == (ssize_t)CAN_MTU);
        CHECK(r.can_id == 0x203 && r.len == 8 && memcmp(r.data, payload, 8) == 0);
        /* a classic frame longer than 8 bytes is refused before the kernel */
        f.len = 12;
        CHECK(endless_socketcan_send(&a, &f, 0, &again) == ENDLESS_E_ARG);
    }

    /* ---- error frames ---- */
    {
        CHECK(peer_send(peer, CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC, 0));
        struct can_frame ef;
        memset(&ef, 0, sizeof ef);
        ef.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
        ef.len = CAN_ERR_DLC;
        ef.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
        CHECK(write(peer, &ef, sizeof ef) == (ssize_t)sizeof ef);
        ef.data[1] = CAN_ERR_CRTL_RX_WARNING;
        CHECK(write(peer, &ef, sizeof ef) == (ssize_t)sizeof ef);
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
        endless_socketcan_err_t kinds[3] = {0};
        size_t k = 0;
        for (int i = 0; i < 10 && k < 3; ++i) {
            struct canfd_frame f;
            int fd = 0, got = 0;
            if (endless_socketcan_recv(&a, &f, &fd, &got) == ENDLESS_OK && got) {
                CHECK((f.can_id & CAN_ERR_FLAG) != 0);
                kinds[k++] = endless_socketcan_error_kind(&f);
            }
        }
        CHECK(k == 3);
        CHECK(kinds[0] == ENDLESS_SOCKETCAN_ERR_BUSOFF);
        CHECK(kinds[1] == ENDLESS_SOCKETCAN_ERR_PASSIVE);
        CHECK(kinds[2] == ENDLESS_SOCKETCAN_ERR_WARNING);
        CHECK(a.stats.rx_errors == 3);
        CHECK(a.stats.rx_frames == 6); /* error frames are not data frames */
        /* socket c sees the error frames too: every port socket watches its bus */
        n = drain(&c, ids, lens, 64);
        CHECK(n == 3);
    }

    /* ---- CAN FD ---- */
    if (fd_if) {
        struct canfd_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = 0x185;
        f.len = 12;
        f.flags = CANFD_BRS;
        f.data[11] = 0xA5;
        CHECK(write(peer, &f, CANFD_MTU) == (ssize_t)CANFD_MTU);
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
        struct canfd_frame r;
        int fd = 0, got = 0;
        CHECK(endless_socketcan_recv(&a, &r, &fd, &got) == ENDLESS_OK);
        CHECK(got == 1 && fd == 1 && r.len == 12 && r.data[11] == 0xA5);
        f.can_id = 0x205;
        f.len = 16;
        int again = 0;
        CHECK(endless_socketcan_send(&a, &f, 1, &again) == ENDLESS_OK);
        ssize_t pr = peer_recv(peer, &r, 500);
        CHECK(pr == (ssize_t)CANFD_MTU && r.can_id == 0x205 && r.len == 16);
        f.len = 13; /* not a CAN FD length */
        CHECK(endless_socketcan_send(&a, &f, 1, &again) == ENDLESS_E_ARG);
        endless_socketcan_t d;
        CHECK(endless_socketcan_open(&d, ifname, nodes_c, 1, 1, &err) == ENDLESS_OK);
        endless_socketcan_close(&d);
    } else {
        struct canfd_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = 0x205;
        f.len = 8;
        int again = 0;
        CHECK(endless_socketcan_send(&a, &f, 1, &again) ==
              ENDLESS_E_ARG); /* FD on a classic socket */
        endless_socketcan_t d;
        CHECK(endless_socketcan_open(&d, ifname, nodes_c, 1, 1, &err) == ENDLESS_E_BUS);
        CHECK(err == 0 && d.fd == -1);
    }

    /* ---- a burst with a tiny send buffer: ENOBUFS/EAGAIN counted, never fatal ---- */
    uint64_t provoked = 0;
    {
        int tiny = 1; /* the kernel rounds up to its minimum */
        CHECK(setsockopt(a.fd, SOL_SOCKET, SO_SNDBUF, &tiny, sizeof tiny) == 0);
        const uint64_t before = a.stats.tx_frames + a.stats.tx_enobufs + a.stats.tx_errors;
        const int attempts = 20000;
        struct canfd_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = 0x203;
        f.len = 8;
        for (int i = 0; i < attempts; ++i) {
            int again = 0;
            (void)endless_socketcan_send(&a, &f, 0, &again);
        }
        const uint64_t after = a.stats.tx_frames + a.stats.tx_enobufs + a.stats.tx_errors;
        CHECK(after - before == (uint64_t)attempts);
        CHECK(a.stats.tx_errors == 0);
        provoked = a.stats.tx_enobufs;
        /* let the peer's queue empty */
        struct canfd_frame r;
        while (peer_recv(peer, &r, 50) > 0) {
        }
    }

    /* ---- the transmit queue on the real socket: every frame goes out, in order ---- */
    {
        static endless_txq_t q;
        endless_txq_init(&q);
        endless_txq_item_t items[ENDLESS_TXQ_CAP];
        memset(items, 0, sizeof items);
        for (int i = 0; i < ENDLESS_TXQ_CAP; ++i) {
            items[i].frame.can_id = 0x603; /* SDO requests: never superseded */
            items[i].frame.len = 8;
            items[i].frame.data[0] = (uint8_t)i;
        }
        CHECK(endless_txq_push(&q, items, ENDLESS_TXQ_CAP) == ENDLESS_OK);
        int rounds = 0;
        int seen = 0, in_order = 1;
        while ((q.n > 0 || seen < ENDLESS_TXQ_CAP) && rounds < 2000) {
            (void)endless_txq_flush(&q, send_cb, &a, NULL);
            struct canfd_frame r;
            while (peer_recv(peer, &r, q.n > 0 ? 0 : 20) > 0) {
                if (r.can_id == 0x603) {
                    in_order &= (r.data[0] == (uint8_t)seen);
                    ++seen;
                }
            }
            ++rounds;
        }
        CHECK(q.n == 0);
        CHECK(seen == ENDLESS_TXQ_CAP);
        CHECK(in_order);
        CHECK(q.failed == 0 && q.overflow == 0);
    }

    /* ---- a hard send error (interface down: ENETDOWN) is counted, not retried (root only) ---- */
    int down_checked = 0;
    if (geteuid() == 0) {
        struct ifreq ifr;
        memset(&ifr, 0, sizeof ifr);
        snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
        if (ioctl(a.fd, SIOCGIFFLAGS, &ifr) == 0) {
            const short up_flags = ifr.ifr_flags;
            ifr.ifr_flags = (short)(up_flags & ~IFF_UP);
            if (ioctl(a.fd, SIOCSIFFLAGS, &ifr) == 0) {
                down_checked = 1;
                struct canfd_frame f;
                memset(&f, 0, sizeof f);
                f.can_id = 0x203;
                f.len = 8;
                const uint64_t errors_before = a.stats.tx_errors;
                int again = 1;
                CHECK(endless_socketcan_send(&a, &f, 0, &again) == ENDLESS_E_BUS);
                CHECK(again == 0);
                CHECK(a.stats.tx_errors == errors_before + 1);
                CHECK(a.stats.last_errno == ENETDOWN);
                /* through the queue: the frame is dropped and counted, the queue empties */
                static endless_txq_t q2;
                endless_txq_init(&q2);
                endless_txq_item_t it;
                memset(&it, 0, sizeof it);
                it.frame = f;
                endless_txq_push(&q2, &it, 1);
                CHECK(endless_txq_flush(&q2, send_cb, &a, NULL) == ENDLESS_E_BUS);
                CHECK(q2.n == 0 && q2.failed == 1);
                ifr.ifr_flags = up_flags;
                CHECK(ioctl(a.fd, SIOCSIFFLAGS, &ifr) == 0);
                CHECK(endless_socketcan_send(&a, &f, 0, &again) ==
                      ENDLESS_OK); /* up again: sends */
            }
        }
    }

    /* ---- a missing interface ---- */
    {
        endless_socketcan_t m;
        CHECK(endless_socketcan_open(&m, "nosuchcan9", nodes_a, 2, 0, &err) == ENDLESS_E_BUS);
        CHECK(err == ENODEV && m.fd == -1);
        CHECK(endless_socketcan_open(&m, ifname, nodes_a, 0, 0, &err) == ENDLESS_E_ARG);
        const uint8_t bad_node[] = {0};
        CHECK(endless_socketcan_open(&m, ifname, bad_node, 1, 0, &err) == ENDLESS_E_RANGE);
    }

    /* ---- bus-off recovery: the controller restart (IFLA_CAN_RESTART) is refused on vcan,
     * which has no controller (EOPNOTSUPP; EPERM without CAP_NET_ADMIN): a clear error, the
     * port goes on (docs/safety.md) ---- */
    {
        int rerr = 0;
        CHECK(endless_socketcan_restart(a.ifindex, &rerr) == ENDLESS_E_BUS);
        CHECK(rerr == EOPNOTSUPP || rerr == EPERM);
        printf("test_socketcan: restart of %s refused: %s\n", ifname, strerror(rerr));
        CHECK(endless_socketcan_restart(0, &rerr) == ENDLESS_E_ARG);
        CHECK(a.fd >= 0); /* the bus's socket is untouched */
    }

    /* ---- receive times: the kernel's stamp of the frame, between the send and the read
     * on the real-time clock (issue 16, finding 9b: the port stamps frames as received) ---- */
    {
        endless_socketcan_t e; /* its own socket: the counts of a are checked above */
        CHECK(endless_socketcan_open(&e, ifname, nodes_a, 2, 0, &err) == ENDLESS_OK);
        CHECK(e.stamps == 1);
        const int p2 = open_peer(ifname, fd_if); /* a fresh sender after the interface's down/up */
        CHECK(p2 >= 0);
        struct timespec r0, r1;
        clock_gettime(CLOCK_REALTIME, &r0);
        CHECK(peer_send(p2, 0x183, 8, 0x42) == 1);
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
        struct canfd_frame f;
        int fd = 0, got = 0;
        int64_t rx_ns = 0;
        CHECK(endless_socketcan_recv_at(&e, &f, &fd, &got, &rx_ns) == ENDLESS_OK);
        clock_gettime(CLOCK_REALTIME, &r1);
        CHECK(got == 1 && f.can_id == 0x183);
        const int64_t t0 = (int64_t)r0.tv_sec * 1000000000 + r0.tv_nsec;
        const int64_t t1 = (int64_t)r1.tv_sec * 1000000000 + r1.tv_nsec;
        CHECK(rx_ns >= t0 && rx_ns <= t1);
        got = 1;
        rx_ns = 1;
        CHECK(endless_socketcan_recv_at(&e, &f, &fd, &got, &rx_ns) == ENDLESS_OK);
        CHECK(got == 0 && rx_ns == 0); /* nothing waiting: no stamp */
        endless_socketcan_close(&e);
        close(p2);
    }

    endless_socketcan_close(&a);
    endless_socketcan_close(&a); /* idempotent */
    endless_socketcan_close(&c);
    close(peer);
    printf("test_socketcan: %s %s: %d checks, %d failed; mtu %d (%s); ENOBUFS/EAGAIN provoked %llu "
           "times; "
           "interface-down send %s\n",
           failures ? "FAIL" : "PASS", ifname, checks, failures, a.mtu,
           fd_if ? "CAN FD" : "classic", (unsigned long long)provoked,
           down_checked ? "checked" : "not checked (not root)");
    return failures ? 1 : 0;
}
