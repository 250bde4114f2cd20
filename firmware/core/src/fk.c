/* Forward kinematics by Levenberg-Marquardt (fk.h). */
#include "endless/fw/fk.h"

#include <math.h>
#include <string.h>

#include "endless/linalg.h"

/* the numerics in the step's format (real.h); lengths and poses cross the API as double */
typedef endless_fw_real_t real;
#if defined(ENDLESS_FW_F32)
#define FK_TINY_RAD 1e-30f /* no rotation below this */
#else
#define FK_TINY_RAD 1e-300
#endif

#define ENDLESS_PI 3.14159265358979323846

void endless_fw_fk_opts_default(endless_fw_fk_opts_t *opts)
{
    if (opts == NULL) {
        return;
    }
    opts->max_iter = 10;
    opts->tol_m = ENDLESS_FW_FK_TOL_M;
    opts->lambda0 = 1e-3;
}

/* residuals e_i = |l_i(pose)| - l_i at a pose given by r and R; max |e| and sum e^2 */
static endless_status_t residuals(const endless_fw_model_t *model, endless_fw_data_t *data,
                                  const real r[3], const real R[9], const real *len, real e[],
                                  real *emax, real *ssq)
{
    endless_fw_pose_t p;
    memcpy(p.r, r, sizeof p.r);
    memcpy(p.R, R, sizeof p.R);
    const endless_status_t st = endless_fw_r_ik(model, &p, data);
    if (st != ENDLESS_OK) {
        return st;
    }
    real mx = 0, s = 0;
    for (uint8_t i = 0; i < model->m; i++) {
        e[i] = data->length[i] - len[i];
        mx = endless_fw_r_fmax(mx, endless_fw_r_fabs(e[i]));
        s += e[i] * e[i];
    }
    if (!isfinite(s)) {
        return ENDLESS_E_NONFINITE;
    }
    *emax = mx;
    *ssq = s;
    return ENDLESS_OK;
}

/* R <- exp([w]) R (Rodrigues) */
static void rotate_left(const real w[3], real R[9])
{
    const real th = endless_fw_r_sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (th < FK_TINY_RAD) {
        return;
    }
    const real k[3] = {w[0] / th, w[1] / th, w[2] / th};
    const real s = endless_fw_r_sin(th), c = (real)1 - endless_fw_r_cos(th);
    const real K[9] = {0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0};
    real K2[9], E[9], out[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            real acc = 0;
            for (int l = 0; l < 3; l++) {
                acc += K[3 * i + l] * K[3 * l + j];
            }
            K2[3 * i + j] = acc;
        }
    }
    for (int i = 0; i < 9; i++) {
        E[i] = ((i % 4) == 0 ? (real)1 : (real)0) + s * K[i] + c * K2[i];
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            real acc = 0;
            for (int l = 0; l < 3; l++) {
                acc += E[3 * i + l] * R[3 * l + j];
            }
            out[3 * i + j] = acc;
        }
    }
    memcpy(R, out, sizeof out);
}

static endless_status_t pose_out(const real r[3], const real R[9], double yaw_ref, double pose[6])
{
    real ro = 0, pi_ = 0, ya_r = 0;
    const endless_status_t st = endless_fw_r_rot_to_rpy(R, &ro, &pi_, &ya_r);
    if (st != ENDLESS_OK) {
        return st;
    }
    /* unwrap yaw to within pi of the warm start (in double: the yaw of many turns) */
    double ya = (double)ya_r;
    const double turns = round((yaw_ref - ya) / (2.0 * ENDLESS_PI));
    ya += turns * 2.0 * ENDLESS_PI;
    pose[0] = (double)r[0];
    pose[1] = (double)r[1];
    pose[2] = (double)r[2];
    pose[3] = (double)ro;
    pose[4] = (double)pi_;
    pose[5] = ya;
    return ENDLESS_OK;
}

endless_status_t endless_fw_fk(const endless_fw_model_t *model, endless_fw_data_t *data,
                               const double length_m[], double pose[6],
                               const endless_fw_fk_opts_t *opts, endless_fw_fk_info_t *info)
{
    endless_fw_fk_opts_t o;
    if (opts == NULL) {
        endless_fw_fk_opts_default(&o);
    } else {
        o = *opts;
    }
    if (model == NULL || data == NULL || length_m == NULL || pose == NULL || data->m != model->m ||
        o.max_iter < 1u || o.max_iter > 100u || !(o.tol_m > 0.0) || !(o.lambda0 >= 0.0) ||
        !isfinite(o.lambda0)) {
        return ENDLESS_E_ARG;
    }
    const uint8_t m = model->m;
    for (uint8_t i = 0; i < m; i++) {
        if (!isfinite(length_m[i])) {
            return ENDLESS_E_NONFINITE;
        }
    }
    for (int k = 0; k < 6; k++) {
        if (!isfinite(pose[k])) {
            return ENDLESS_E_NONFINITE;
        }
    }

    real r[3] = {(real)pose[0], (real)pose[1], (real)pose[2]};
    real R[9];
    const double yaw_ref = pose[5];
#if defined(ENDLESS_FW_F32)
    /* the yaw of many turns reduced to one turn before it becomes a float */
    const double yaw0 = yaw_ref - 2.0 * ENDLESS_PI * round(yaw_ref / (2.0 * ENDLESS_PI));
#else
    const double yaw0 = yaw_ref;
#endif
    endless_status_t st = endless_fw_r_rot_from_rpy((real)pose[3], (real)pose[4], (real)yaw0, R);
    if (st != ENDLESS_OK) {
        return st;
    }
    real len[ENDLESS_MAX_CABLES];
    for (uint8_t i = 0; i < m; i++) {
        len[i] = (real)length_m[i];
    }
    const real tol = (real)o.tol_m;
    real e[ENDLESS_MAX_CABLES];
    real emax = 0, ssq = 0;
    st = residuals(model, data, r, R, len, e, &emax, &ssq);
    if (st != ENDLESS_OK) {
        return st;
    }
    real lambda = (real)o.lambda0;
    uint8_t it = 0;
    endless_status_t result = ENDLESS_E_TIMEOUT;
    if (emax <= tol) {
        result = ENDLESS_OK;
    }
    while (result != ENDLESS_OK && it < o.max_iter) {
        it++;
        /* normal equations at the current pose (data holds its IK) */
        real G[36] = {0};
        real g[6] = {0};
        for (uint8_t i = 0; i < m; i++) {
            for (int a = 0; a < 6; a++) {
                g[a] += data->at[a][i] * e[i];
                for (int b = 0; b <= a; b++) {
                    G[6 * a + b] += data->at[a][i] * data->at[b][i];
                }
            }
        }
        for (int a = 0; a < 6; a++) {
            for (int b = a + 1; b < 6; b++) {
                G[6 * a + b] = G[6 * b + a];
            }
        }
        /* a few damping increases per iteration; each is one trial pose */
        uint8_t accepted = 0;
        for (int trial = 0; trial < 8 && !accepted; trial++) {
            real H[36];
            memcpy(H, G, sizeof H);
            for (int a = 0; a < 6; a++) {
                H[7 * a] += lambda * G[7 * a] + (real)1e-12;
            }
            endless_fw_chol6_t c;
            st = endless_fw_r_chol6_factor(6, H, (real)1e-14, &c);
            if (st != ENDLESS_OK) {
                lambda = (lambda > 0) ? lambda * (real)10 : (real)1e-3;
                continue;
            }
            real dx[6];
            st = endless_fw_r_chol6_solve(&c, g, dx);
            if (st != ENDLESS_OK) {
                return st;
            }
            real r2[3] = {r[0] + dx[0], r[1] + dx[1], r[2] + dx[2]};
            real R2[9];
            memcpy(R2, R, sizeof R2);
            rotate_left(dx + 3, R2);
            real e2[ENDLESS_MAX_CABLES];
            real emax2 = 0, ssq2 = 0;
            st = residuals(model, data, r2, R2, len, e2, &emax2, &ssq2);
            if (st == ENDLESS_OK && ssq2 < ssq) {
                memcpy(r, r2, sizeof r);
                memcpy(R, R2, sizeof R);
                memcpy(e, e2, sizeof(real) * m);
                emax = emax2;
                ssq = ssq2;
                lambda *= (real)0.1;
                accepted = 1;
            } else {
                lambda = (lambda > 0) ? lambda * (real)10 : (real)1e-3;
            }
        }
        if (!accepted) {
            /* data holds the IK of the last trial: restore the accepted pose's */
            (void)residuals(model, data, r, R, len, e, &emax, &ssq);
            break;
        }
        if (emax <= tol) {
            result = ENDLESS_OK;
        }
    }
    st = pose_out(r, R, yaw_ref, pose);
    if (st != ENDLESS_OK) {
        return st;
    }
    if (info != NULL) {
        info->iterations = it;
        info->residual_m = (double)emax;
    }
    return result;
}
