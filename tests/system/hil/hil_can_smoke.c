/* hil_can_smoke: two raw CAN sockets on one interface, one frame each way.
 *
 *   hil_can_smoke [IFACE]      (default vcan0)
 *
 * The first check of the HIL set-up (scripts/hil-vm, tests/system/hil/run): the kernel has CAN and
 * vcan, raw sockets bind, a frame sent on one socket arrives intact on the other.
 * Prints one line "can-smoke: ok IFACE" and exits 0, or one line naming the failed step and
 * exits 1. Linux only. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

static int open_bound(const char *ifname)
{
    int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s < 0) {
        fprintf(stderr, "can-smoke: socket(PF_CAN): %s\n", strerror(errno));
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "can-smoke: interface %s: %s\n", ifname, strerror(errno));
        close(s);
        return -1;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "can-smoke: bind %s: %s\n", ifname, strerror(errno));
        close(s);
        return -1;
    }
    return s;
}

static int send_recv(int tx, int rx, canid_t id, const char *ifname)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id;
    f.can_dlc = 8;
    for (int i = 0; i < 8; ++i) {
        f.data[i] = (unsigned char)(0x11 * (i + 1) ^ (id & 0xFF));
    }
    if (write(tx, &f, sizeof f) != (ssize_t)sizeof f) {
        fprintf(stderr, "can-smoke: write on %s: %s\n", ifname, strerror(errno));
        return -1;
    }
    struct pollfd p = {.fd = rx, .events = POLLIN};
    if (poll(&p, 1, 2000) != 1) {
        fprintf(stderr, "can-smoke: no frame 0x%03X within 2 s on %s\n", (unsigned)id, ifname);
        return -1;
    }
    struct can_frame g;
    if (read(rx, &g, sizeof g) != (ssize_t)sizeof g) {
        fprintf(stderr, "can-smoke: read on %s: %s\n", ifname, strerror(errno));
        return -1;
    }
    if (g.can_id != f.can_id || g.can_dlc != f.can_dlc || memcmp(g.data, f.data, 8) != 0) {
        fprintf(stderr, "can-smoke: frame 0x%03X arrived altered on %s\n", (unsigned)id, ifname);
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *ifname = argc > 1 ? argv[1] : "vcan0";
    int a = open_bound(ifname);
    int b = a < 0 ? -1 : open_bound(ifname);
    int rc = 1;
    if (a >= 0 && b >= 0 && send_recv(a, b, 0x123, ifname) == 0 &&
        send_recv(b, a, 0x456, ifname) == 0) {
        printf("can-smoke: ok %s\n", ifname);
        rc = 0;
    }
    if (a >= 0) {
        close(a);
    }
    if (b >= 0) {
        close(b);
    }
    return rc;
}
