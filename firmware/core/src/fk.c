/* Forward kinematics by Levenberg-Marquardt (fk.h). */
#include "endless/fw/fk.h"

#include <math.h>
#include <string.h>

#include "endless/linalg.h"

#define ENDLESS_PI 3.14159265358979323846

void endless_fw_fk_opts_default(endless_fw_fk_opts_t *opts)
{
    if (opts == NULL)
        return;
    opts->max_iter = 10;
    opts->tol_m = 1e-7;
    opts->lambda0 = 1e-3;
}

/* residuals e_i = |l_i(pose)| - l_i at a pose given by r and R; max |e| and sum e^2 */
static endless_status_t residuals(const endless_model_f64_t *model, endless_data_f64_t *data,
                                  const double r[3], const double R[9], const double *len,
                                  double e[], double *emax, double *ssq)
{
    endless_pose_f64_t p;
    memcpy(p.r, r, sizeof p.r);
    memcpy(p.R, R, sizeof p.R);
    const endless_status_t st = endless_ik_f64(model, &p, data);
    if (st != ENDLESS_OK)
        return st;
    double mx = 0.0, s = 0.0;
    for (uint8_t i = 0; i < model->m; i++) {
        e[i] = data->length[i] - len[i];
        mx = fmax(mx, fabs(e[i]));
        s += e[i] * e[i];
    }
    if (!isfinite(s))
        return ENDLESS_E_NONFINITE;
    *emax = mx;
    *ssq = s;
    return ENDLESS_OK;
}

/* R <- exp([w]) R (Rodrigues) */
static void rotate_left(const double w[3], double R[9])
{
    const double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (th < 1e-300)
        return;
    const double k[3] = {w[0] / th, w[1] / th, w[2] / th};
    const double s = sin(th), c = 1.0 - cos(th);
    const double K[9] = {0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0};
    double K2[9], E[9], out[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double acc = 0.0;
            for (int l = 0; l < 3; l++)
                acc += K[3 * i + l] * K[3 * l + j];
            K2[3 * i + j] = acc;
        }
    for (int i = 0; i < 9; i++)
        E[i] = ((i % 4) == 0 ? 1.0 : 0.0) + s * K[i] + c * K2[i];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double acc = 0.0;
            for (int l = 0; l < 3; l++)
                acc += E[3 * i + l] * R[3 * l + j];
            out[3 * i + j] = acc;
        }
    memcpy(R, out, sizeof out);
}

static endless_status_t pose_out(const double r[3], const double R[9], double yaw_ref, double pose[6])
{
    double ro = 0.0, pi_ = 0.0, ya = 0.0;
    const endless_status_t st = endless_rot_to_rpy_f64(R, &ro, &pi_, &ya);
    if (st != ENDLESS_OK)
        return st;
    /* unwrap yaw to within pi of the warm start */
    const double turns = round((yaw_ref - ya) / (2.0 * ENDLESS_PI));
    ya += turns * 2.0 * ENDLESS_PI;
    pose[0] = r[0];
    pose[1] = r[1];
    pose[2] = r[2];
    pose[3] = ro;
    pose[4] = pi_;
    pose[5] = ya;
    return ENDLESS_OK;
}

endless_status_t endless_fw_fk(const endless_model_f64_t *model, endless_data_f64_t *data,
                               const double length_m[], double pose[6],
                               const endless_fw_fk_opts_t *opts, endless_fw_fk_info_t *info)
{
    endless_fw_fk_opts_t o;
    if (opts == NULL)
        endless_fw_fk_opts_default(&o);
    else
        o = *opts;
    if (model == NULL || data == NULL || length_m == NULL || pose == NULL || data->m != model->m ||
        o.max_iter < 1u || o.max_iter > 100u || !(o.tol_m > 0.0) || !(o.lambda0 >= 0.0) ||
        !isfinite(o.lambda0))
        return ENDLESS_E_ARG;
    const uint8_t m = model->m;
    for (uint8_t i = 0; i < m; i++)
        if (!isfinite(length_m[i]))
            return ENDLESS_E_NONFINITE;
    for (int k = 0; k < 6; k++)
        if (!isfinite(pose[k]))
            return ENDLESS_E_NONFINITE;

    double r[3] = {pose[0], pose[1], pose[2]};
    double R[9];
    endless_status_t st = endless_rot_from_rpy_f64(pose[3], pose[4], pose[5], R);
    if (st != ENDLESS_OK)
        return st;
    const double yaw_ref = pose[5];
    double e[ENDLESS_MAX_CABLES];
    double emax = 0.0, ssq = 0.0;
    st = residuals(model, data, r, R, length_m, e, &emax, &ssq);
    if (st != ENDLESS_OK)
        return st;
    double lambda = o.lambda0;
    uint8_t it = 0;
    endless_status_t result = ENDLESS_E_TIMEOUT;
    if (emax <= o.tol_m)
        result = ENDLESS_OK;
    while (result != ENDLESS_OK && it < o.max_iter) {
        it++;
        /* normal equations at the current pose (data holds its IK) */
        double G[36] = {0};
        double g[6] = {0};
        for (uint8_t i = 0; i < m; i++) {
            for (int a = 0; a < 6; a++) {
                g[a] += data->at[a][i] * e[i];
                for (int b = 0; b <= a; b++)
                    G[6 * a + b] += data->at[a][i] * data->at[b][i];
            }
        }
        for (int a = 0; a < 6; a++)
            for (int b = a + 1; b < 6; b++)
                G[6 * a + b] = G[6 * b + a];
        /* a few damping increases per iteration; each is one trial pose */
        uint8_t accepted = 0;
        for (int trial = 0; trial < 8 && !accepted; trial++) {
            double H[36];
            memcpy(H, G, sizeof H);
            for (int a = 0; a < 6; a++)
                H[7 * a] += lambda * G[7 * a] + 1e-12;
            endless_chol6_f64_t c;
            st = endless_chol6_factor_f64(6, H, 1e-14, &c);
            if (st != ENDLESS_OK) {
                lambda = (lambda > 0.0) ? lambda * 10.0 : 1e-3;
                continue;
            }
            double dx[6];
            st = endless_chol6_solve_f64(&c, g, dx);
            if (st != ENDLESS_OK)
                return st;
            double r2[3] = {r[0] + dx[0], r[1] + dx[1], r[2] + dx[2]};
            double R2[9];
            memcpy(R2, R, sizeof R2);
            rotate_left(dx + 3, R2);
            double e2[ENDLESS_MAX_CABLES];
            double emax2 = 0.0, ssq2 = 0.0;
            st = residuals(model, data, r2, R2, length_m, e2, &emax2, &ssq2);
            if (st == ENDLESS_OK && ssq2 < ssq) {
                memcpy(r, r2, sizeof r);
                memcpy(R, R2, sizeof R);
                memcpy(e, e2, sizeof(double) * m);
                emax = emax2;
                ssq = ssq2;
                lambda *= 0.1;
                accepted = 1;
            } else {
                lambda = (lambda > 0.0) ? lambda * 10.0 : 1e-3;
            }
        }
        if (!accepted) {
            /* data holds the IK of the last trial: restore the accepted pose's */
            (void)residuals(model, data, r, R, length_m, e, &emax, &ssq);
            break;
        }
        if (emax <= o.tol_m)
            result = ENDLESS_OK;
    }
    st = pose_out(r, R, yaw_ref, pose);
    if (st != ENDLESS_OK)
        return st;
    if (info != NULL) {
        info->iterations = it;
        info->residual_m = emax;
    }
    return result;
}
