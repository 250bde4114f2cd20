/* LCM publisher thread (publisher.h). */
#define _GNU_SOURCE
#include "publisher.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

static int64_t now_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void note_time(endless_pub_t *p, int64_t dt)
{
    int64_t max = atomic_load_explicit(&p->publish_max_ns, memory_order_relaxed);
    if (dt > max) {
        atomic_store_explicit(&p->publish_max_ns, dt, memory_order_relaxed);
    }
}

/* Publish everything waiting; events first (they are rarer and matter more). */
static void drain(endless_pub_t *p)
{
    endless_pub_event_t ev;
    endless_telemetry_t tel;
    for (;;) {
        int did = 0;
        while (endless_spsc_pop(&p->ev, &ev)) {
            ev.text[ENDLESS_PUB_TEXT_LEN - 1] = '\0';
            endless_event_t m;
            m.utime = ev.utime;
            m.cycle = ev.cycle;
            m.code = ev.code;
            m.severity = ev.severity;
            m.state = ev.state;
            m.cable = ev.cable;
            m.bus = ev.bus;
            m.node = ev.node;
            m.value = ev.value;
            m.limit = ev.limit;
            m.text = ev.text;
            int64_t t0 = now_ns();
            int rc = endless_event_t_publish(p->lcm, p->ch_event, &m);
            note_time(p, now_ns() - t0);
            if (rc != 0) {
                atomic_fetch_add(&p->errors, 1);
            } else {
                atomic_fetch_add(&p->ev_published, 1);
            }
            did = 1;
        }
        if (endless_spsc_pop(&p->tel, &tel)) {
            int64_t t0 = now_ns();
            int rc = endless_telemetry_t_publish(p->lcm, p->ch_telemetry, &tel);
            note_time(p, now_ns() - t0);
            if (rc != 0) {
                atomic_fetch_add(&p->errors, 1);
            } else {
                atomic_fetch_add(&p->tel_published, 1);
            }
            did = 1;
        }
        if (!did) {
            return;
        }
    }
}

static void *run(void *arg)
{
    endless_pub_t *p = arg;
    const struct timespec poll = {(time_t)(p->poll_us / 1000000u),
                                  (long)(p->poll_us % 1000000u) * 1000L};
    for (;;) {
        const int stop = atomic_load(&p->stop);
        drain(p);
        if (stop) {
            return NULL; /* stop was set before this drain: everything queued went out */
        }
        (void)nanosleep(&poll, NULL);
    }
}

static int prefix_ok(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n > 48) {
        return 0;
    }
    for (size_t i = 0; i < n; ++i) {
        char c = s[i];
        int ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                 c == '_' || c == '-' || c == '.' || c == '/';
        if (!ok) {
            return 0;
        }
    }
    return 1;
}

endless_status_t endless_pub_start(endless_pub_t *p, lcm_t *lcm, const char *prefix,
                                   uint32_t poll_us)
{
    if (p == NULL || lcm == NULL || poll_us > 1000000u) {
        return ENDLESS_E_ARG;
    }
    if (prefix == NULL) {
        prefix = ENDLESS_PUB_DEFAULT_PREFIX;
    }
    if (!prefix_ok(prefix)) {
        return ENDLESS_E_ARG;
    }
    memset(p, 0, sizeof *p);
    p->lcm = lcm;
    p->poll_us = poll_us ? poll_us : ENDLESS_PUB_POLL_US;
    (void)snprintf(p->ch_telemetry, sizeof p->ch_telemetry, "%s_TELEMETRY", prefix);
    (void)snprintf(p->ch_event, sizeof p->ch_event, "%s_EVENT", prefix);
    if (endless_spsc_init(&p->tel, p->tel_buf, ENDLESS_PUB_TELEMETRY_SLOTS, sizeof p->tel_buf[0]) !=
            ENDLESS_OK ||
        endless_spsc_init(&p->ev, p->ev_buf, ENDLESS_PUB_EVENT_SLOTS, sizeof p->ev_buf[0]) !=
            ENDLESS_OK) {
        return ENDLESS_E_ARG;
    }
    atomic_init(&p->stop, 0);
    atomic_init(&p->tel_published, 0);
    atomic_init(&p->ev_published, 0);
    atomic_init(&p->errors, 0);
    atomic_init(&p->publish_max_ns, 0);
    if (pthread_create(&p->thread, NULL, run, p) != 0) {
        return ENDLESS_E_STATE;
    }
    p->running = 1;
    return ENDLESS_OK;
}

int endless_pub_telemetry(endless_pub_t *p, const endless_telemetry_t *msg)
{
    if (p == NULL || msg == NULL || !p->running) {
        return 0;
    }
    return endless_spsc_push(&p->tel, msg);
}

int endless_pub_event(endless_pub_t *p, const endless_pub_event_t *ev)
{
    if (p == NULL || ev == NULL || !p->running) {
        return 0;
    }
    return endless_spsc_push(&p->ev, ev);
}

void endless_pub_stop(endless_pub_t *p)
{
    if (p == NULL || !p->running) {
        return;
    }
    atomic_store(&p->stop, 1);
    (void)pthread_join(p->thread, NULL);
    p->running = 0;
}

void endless_pub_stats(endless_pub_t *p, endless_pub_stats_t *out)
{
    if (out == NULL) {
        return;
    }
    memset(out, 0, sizeof *out);
    if (p == NULL) {
        return;
    }
    out->telemetry_published = atomic_load(&p->tel_published);
    out->telemetry_dropped = atomic_load(&p->tel.dropped);
    out->events_published = atomic_load(&p->ev_published);
    out->events_dropped = atomic_load(&p->ev.dropped);
    out->publish_errors = atomic_load(&p->errors);
    out->publish_max_ns = atomic_load(&p->publish_max_ns);
    out->telemetry_high_water = atomic_load(&p->tel.high_water);
    out->events_high_water = atomic_load(&p->ev.high_water);
}
