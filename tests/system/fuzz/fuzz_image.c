/* libFuzzer target of the robot image parser (common/src/image.c): any input must be
 * refused with a reason or give a view whose every part lies inside the input and whose
 * queries behave. Built and run by scripts/fuzz (clang, -fsanitize=fuzzer,address,undefined). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "endless/image.h"

static void require(int ok)
{
    if (!ok) {
        __builtin_trap();
    }
}

static void check_map(const endless_image_map_t *m, const uint8_t *data, size_t size)
{
    const size_t cells = (size_t)m->nx * m->ny * m->nz;
    require(cells >= 1u);
    require(m->bits >= data && m->bits + (cells + 7u) / 8u <= data + size);
    require(isfinite(m->cell_m) && m->cell_m > 0.0);
    /* every bit readable, the last one too */
    require(endless_image_map_bit(m, m->nx - 1u, m->ny - 1u, m->nz - 1u) <= 1);
    require(endless_image_map_bit(m, m->nx, 0, 0) == 0);
}

static void run(const uint8_t *data, size_t size)
{
    endless_image_t img;
    endless_image_fault_t fault;
    const endless_status_t st = endless_image_parse(data, size, &img, &fault);
    if (st != ENDLESS_OK) {
        require(fault.reason != ENDLESS_IMAGE_OK && fault.status == st);
        require(memchr(fault.field, '\0', sizeof fault.field) != NULL);
        require(fault.offset <= size);
        require(endless_image_error_str(fault.reason) != NULL);
        return;
    }
    require(fault.reason == ENDLESS_IMAGE_OK);
    require(img.model.m >= ENDLESS_MIN_CABLES && img.model.m <= ENDLESS_MAX_CABLES);
    require(img.n_buses >= 1u && img.n_buses <= ENDLESS_IMAGE_MAX_BUSES);
    for (int i = 0; i < img.model.m; i++) {
        require(img.winch[i].bus < img.n_buses);
        require(img.winch[i].node >= 1u && img.winch[i].node <= 127u);
    }
    require(memchr(img.robot_name, '\0', sizeof img.robot_name) != NULL);
    check_map(&img.workspace, data, size);
    check_map(&img.interference, data, size);
    require(img.workspace.nx == img.interference.nx && img.workspace.ny == img.interference.ny &&
            img.workspace.nz == img.interference.nz);

    /* queries at the grid's corners, centre, just outside, and at points taken from the data */
    const endless_image_map_t *m = &img.workspace;
    double p[3];
    endless_image_pos_t v;
    for (int corner = 0; corner < 8; corner++) {
        for (int a = 0; a < 3; a++) {
            const uint16_t n = a == 0 ? m->nx : a == 1 ? m->ny : m->nz;
            p[a] = m->origin_m[a] + (((corner >> a) & 1) ? (double)(n - 1u) * m->cell_m : 0.0);
        }
        require(endless_image_check_position(&img, p, &v) == ENDLESS_OK);
        require(v != ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    }
    p[0] = m->origin_m[0] - m->cell_m;
    require(endless_image_check_position(&img, p, &v) == ENDLESS_OK &&
            v == ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    double path[4][3];
    for (int s = 0; s < 4; s++) {
        for (int a = 0; a < 3; a++) {
            uint64_t u = 0;
            memcpy(&u, data + ((size_t)(s * 3 + a) * 8u) % (size - 8u), 8);
            path[s][a] = m->origin_m[a] + (double)(u % 100000u) * 1e-4 * 70.0 * m->cell_m;
        }
    }
    size_t bad = 0;
    require(endless_image_check_path(&img, (const double(*)[3])path, 4, &bad, &v) == ENDLESS_OK);
    require(bad <= 4u && ((bad == 4u) == (v == ENDLESS_IMAGE_POS_OK)));
    double rpy[3];
    const uint32_t n_orient =
        (uint32_t)img.orientation.n[0] * img.orientation.n[1] * img.orientation.n[2];
    require(endless_image_orientation_at(&img.orientation, 0, rpy) == ENDLESS_OK);
    require(endless_image_orientation_at(&img.orientation, n_orient - 1u, rpy) == ENDLESS_OK);
    require(isfinite(rpy[0]) && isfinite(rpy[1]) && isfinite(rpy[2]));
    require(endless_image_orientation_at(&img.orientation, n_orient, rpy) == ENDLESS_E_RANGE);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    run(data, size);
    /* Random mutations almost never keep the CRC right, which would stop them at the CRC
     * check: the same input again with its total size and CRC made consistent, so that the
     * section, field, model and map checks are fuzzed too. */
    static uint8_t fixed[8192];
    if (size >= 28u && size <= sizeof fixed) {
        memcpy(fixed, data, size);
        const uint32_t n = (uint32_t)size;
        for (int k = 0; k < 4; k++) {
            fixed[12 + k] = (uint8_t)(n >> (8 * k));
        }
        const uint32_t crc = endless_image_crc32(fixed, size - 4u);
        for (int k = 0; k < 4; k++) {
            fixed[size - 4u + (size_t)k] = (uint8_t)(crc >> (8 * k));
        }
        run(fixed, size);
    }
    return 0;
}
