/* hil_lcm_smoke: LCM's default UDP multicast provider works where the HIL runs.
 *
 *   hil_lcm_smoke [URL]      (default: LCM's default provider, udpm://239.255.76.67:7667)
 *
 * Publishes 20 messages on channel HIL_SMOKE and counts how many come back to its own
 * subscription (multicast loopback). Run it only where multicast stays local: inside the HIL
 * VM or a private network namespace with lo up, multicast on and 224.0.0.0/4 routed to lo
 * (DESIGN.md, network rule). Prints "lcm-smoke: ok N/20" and exits 0 when at least 18 came
 * back, otherwise one line saying what failed and exits 1. */
#include <lcm/lcm.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>

static int g_received;

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    (void)user;
    if (rbuf->data_size == 4 && memcmp(rbuf->data, "ping", 4) == 0) {
        ++g_received;
    }
}

int main(int argc, char **argv)
{
    const char *url = argc > 1 ? argv[1] : NULL;
    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "lcm-smoke: lcm_create(%s) failed\n", url ? url : "default");
        return 1;
    }
    lcm_subscribe(lcm, "HIL_SMOKE", on_message, NULL);
    const int sent = 20;
    for (int i = 0; i < sent; ++i) {
        if (lcm_publish(lcm, "HIL_SMOKE", "ping", 4) != 0) {
            fprintf(stderr, "lcm-smoke: publish %d failed\n", i);
            lcm_destroy(lcm);
            return 1;
        }
        /* drain what has arrived so far, at most 100 ms per message */
        for (;;) {
            int fd = lcm_get_fileno(lcm);
            fd_set set;
            FD_ZERO(&set);
            FD_SET(fd, &set);
            struct timeval tv = {0, i == sent - 1 ? 500000 : 100000};
            if (select(fd + 1, &set, NULL, NULL, &tv) <= 0) {
                break;
            }
            lcm_handle(lcm);
            if (g_received > i) {
                break;
            }
        }
    }
    lcm_destroy(lcm);
    if (g_received < sent - 2) {
        fprintf(stderr, "lcm-smoke: only %d of %d messages came back\n", g_received, sent);
        return 1;
    }
    printf("lcm-smoke: ok %d/%d\n", g_received, sent);
    return 0;
}
