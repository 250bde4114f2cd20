// Feasibility of a pose with each method (cf and icf through the C core).
#include "endless/host/feasibility.hpp"

#include <cstring>

#include "endless/forces.h"
#include "endless/host/error.hpp"

namespace endless {

Method parse_method(const std::string &name)
{
    if (name == "cf") return Method::cf;
    if (name == "icf") return Method::icf;
    if (name == "dykstra") return Method::dykstra;
    if (name == "exact") return Method::exact;
    throw InputError("unknown method '" + name + "' (expected cf, icf, dykstra or exact)");
}

const char *method_name(Method m)
{
    switch (m) {
    case Method::cf: return "cf";
    case Method::icf: return "icf";
    case Method::dykstra: return "dykstra";
    case Method::exact: return "exact";
    }
    return "?";
}

WrenchSet WrenchSet::single(const Wrench &w)
{
    WrenchSet s;
    s.lo = w;
    s.hi = w;
    return s;
}

std::vector<Wrench> WrenchSet::vertices() const
{
    std::vector<int> free_axes;
    for (int k = 0; k < 6; k++) {
        if (lo[k] < hi[k]) {
            free_axes.push_back(k);
        }
    }
    std::vector<Wrench> out;
    const size_t n = size_t(1) << free_axes.size();
    out.reserve(n);
    for (size_t v = 0; v < n; v++) {
        Wrench w = lo;
        for (size_t b = 0; b < free_axes.size(); b++) {
            if ((v >> b) & 1u) {
                w[free_axes[b]] = hi[free_axes[b]];
            }
        }
        out.push_back(w);
    }
    return out;
}

struct PoseEvaluator::Impl {
    Method method;
    DykstraOptions dykstra;
    endless_model_f64_t model;
    endless_data_f64_t data;
    long evaluations = 0;
    long nonconverged = 0;
};

PoseEvaluator::PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra)
    : impl_(std::make_unique<Impl>())
{
    impl_->method = method;
    impl_->dykstra = dykstra;
    impl_->model = robot.model();
    if (endless_data_init_f64(&impl_->model, &impl_->data, nullptr) != ENDLESS_OK) {
        throw InputError("robot model rejected by the core");
    }
}

PoseEvaluator::~PoseEvaluator() = default;
PoseEvaluator::PoseEvaluator(PoseEvaluator &&) noexcept = default;

PoseResult PoseEvaluator::evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                   const Wrench &w)
{
    Impl &s = *impl_;
    s.evaluations++;
    PoseResult res;
    endless_pose_f64_t pose;
    for (int k = 0; k < 3; k++) {
        pose.r[k] = r[k];
        for (int j = 0; j < 3; j++) {
            pose.R[3 * k + j] = R(k, j);
        }
    }
    if (endless_ik_f64(&s.model, &pose, &s.data) != ENDLESS_OK) {
        return res; // a zero-length cable or a non-finite pose: not feasible
    }
    double f[ENDLESS_MAX_CABLES];
    endless_status_t st;
    switch (s.method) {
    case Method::cf: st = endless_fd_cf_f64(&s.model, &s.data, w.data(), nullptr, f, nullptr); break;
    case Method::icf: st = endless_fd_icf_f64(&s.model, &s.data, w.data(), nullptr, f, nullptr); break;
    default: throw Error(std::string("method ") + method_name(s.method) + " is not available yet");
    }
    if (st == ENDLESS_OK) {
        res.feasible = true;
        res.forces = Eigen::Map<Eigen::VectorXd>(f, s.model.m);
    }
    return res;
}

PoseResult PoseEvaluator::evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                   const WrenchSet &ws)
{
    PoseResult last;
    for (const Wrench &w : ws.vertices()) {
        last = evaluate(r, R, w);
        if (!last.feasible) {
            return last;
        }
    }
    return last;
}

long PoseEvaluator::evaluations() const { return impl_->evaluations; }
long PoseEvaluator::dykstra_nonconverged() const { return impl_->nonconverged; }

} // namespace endless
