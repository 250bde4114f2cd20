/* hil_canlog: record every frame on SocketCAN interfaces as a candump-style log.
 *
 *   hil_canlog -o FILE IFACE...
 *
 * One line per frame, the format of `candump -L` (can-utils):
 *   (SECONDS.MICROS) IFACE ID#DATA          classic frame, ID 3 hex digits (11-bit)
 *   (SECONDS.MICROS) IFACE ID##F DATA       CAN FD frame, F = flags nibble (BRS 1, ESI 2)
 *   (SECONDS.MICROS) IFACE 2XXXXXXX#DATA    error frame: ID with CAN_ERR_FLAG, 8 hex digits
 *   (SECONDS.MICROS) IFACE ID#R             remote frame
 * Timestamps: CLOCK_MONOTONIC when the frame was read. Frames of one interface keep their
 * order (one socket each); frames of different interfaces are interleaved as read.
 * Error frames of every class are received (CAN_RAW_ERR_FILTER) and logged.
 * Prints "canlog: recording N interfaces" on stderr once every socket is bound (scenarios
 * wait for that line before starting what they record). Runs until SIGTERM or SIGINT, then flushes,
 * prints "canlog: N frames" on stderr and exits 0; exits 1 when an interface cannot be opened (one
 * line naming it), 2 on a usage error. Started before the programs whose traffic it records
 * (tests/system/hil/scenarios). Linux only. */
#define _GNU_SOURCE
#include <errno.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#define MAX_IFACES 8

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static int open_iface(const char *name)
{
    int s = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK, CAN_RAW);
    if (s < 0) {
        fprintf(stderr, "canlog: %s: socket: %s\n", name, strerror(errno));
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    if (strlen(name) >= sizeof ifr.ifr_name) {
        fprintf(stderr, "canlog: interface name '%s' too long\n", name);
        close(s);
        return -1;
    }
    strcpy(ifr.ifr_name, name);
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        fprintf(stderr, "canlog: interface %s: %s\n", name, strerror(errno));
        close(s);
        return -1;
    }
    int on = 1;
    (void)setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
    can_err_mask_t mask = CAN_ERR_MASK;
    (void)setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask);
    int rcvbuf = 1 << 20;
    (void)setsockopt(s, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s, (struct sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "canlog: bind %s: %s\n", name, strerror(errno));
        close(s);
        return -1;
    }
    return s;
}

static void write_frame(FILE *out, const char *iface, const struct canfd_frame *f, ssize_t n)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    fprintf(out, "(%lld.%06ld) %s ", (long long)ts.tv_sec, ts.tv_nsec / 1000L, iface);
    if (f->can_id & CAN_ERR_FLAG) {
        fprintf(out, "%08X#", (unsigned)(f->can_id & (CAN_ERR_FLAG | CAN_ERR_MASK)));
    } else if (f->can_id & CAN_EFF_FLAG) {
        fprintf(out, "%08X#", (unsigned)(f->can_id & CAN_EFF_MASK));
    } else {
        fprintf(out, "%03X#", (unsigned)(f->can_id & CAN_SFF_MASK));
    }
    if (n == CANFD_MTU) {
        fprintf(out, "#%X", (unsigned)(f->flags & 0x0F));
    } else if (f->can_id & CAN_RTR_FLAG) {
        fputs("R\n", out);
        return;
    }
    for (unsigned i = 0; i < f->len && i < CANFD_MAX_DLEN; ++i) {
        fprintf(out, "%02X", f->data[i]);
    }
    fputc('\n', out);
}

int main(int argc, char **argv)
{
    const char *path = NULL;
    const char *names[MAX_IFACES];
    int n = 0;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            path = argv[++i];
        } else if (argv[i][0] == '-') {
            fprintf(stderr, "canlog: unknown option '%s' (usage: hil_canlog -o FILE IFACE...)\n",
                    argv[i]);
            return 2;
        } else if (n < MAX_IFACES) {
            names[n++] = argv[i];
        } else {
            fprintf(stderr, "canlog: at most %d interfaces\n", MAX_IFACES);
            return 2;
        }
    }
    if (path == NULL || n == 0) {
        fprintf(stderr, "usage: hil_canlog -o FILE IFACE...\n");
        return 2;
    }
    struct pollfd pfd[MAX_IFACES];
    for (int i = 0; i < n; ++i) {
        pfd[i].fd = open_iface(names[i]);
        pfd[i].events = POLLIN;
        if (pfd[i].fd < 0) {
            return 1;
        }
    }
    FILE *out = fopen(path, "w");
    if (out == NULL) {
        fprintf(stderr, "canlog: %s: %s\n", path, strerror(errno));
        return 1;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    unsigned long long frames = 0;
    fprintf(stderr, "canlog: recording %d interface%s\n", n,
            n == 1 ? "" : "s"); /* ready: the scenarios wait for it */
    while (!g_stop) {
        int r = poll(pfd, (nfds_t)n, 200);
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, "canlog: poll: %s\n", strerror(errno));
            break;
        }
        for (int i = 0; r > 0 && i < n; ++i) {
            /* POLLERR: an interface set down (ENETDOWN) reports its error until a read takes
             * it; not reading it would make this loop spin (the lost-bus scenario) */
            if (!(pfd[i].revents & (POLLIN | POLLERR))) {
                continue;
            }
            for (;;) {
                struct canfd_frame f;
                ssize_t got = read(pfd[i].fd, &f, sizeof f);
                if (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
                    fprintf(stderr, "canlog: %s: %s\n", names[i], strerror(errno));
                }
                if (got != CAN_MTU && got != CANFD_MTU) {
                    break;
                }
                write_frame(out, names[i], &f, got);
                ++frames;
            }
        }
    }
    /* what is still queued when the stop came */
    for (int i = 0; i < n; ++i) {
        struct canfd_frame f;
        ssize_t got;
        while ((got = read(pfd[i].fd, &f, sizeof f)) == CAN_MTU || got == CANFD_MTU) {
            write_frame(out, names[i], &f, got);
            ++frames;
        }
        close(pfd[i].fd);
    }
    if (fclose(out) != 0) {
        fprintf(stderr, "canlog: %s: %s\n", path, strerror(errno));
        return 1;
    }
    fprintf(stderr, "canlog: %llu frames\n", frames);
    return 0;
}
