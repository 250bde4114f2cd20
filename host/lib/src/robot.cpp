// Robot: model conversion and the parametric families (JSON lives in robot_json.cpp).
#include "endless/host/robot.hpp"

#include <cmath>
#include <cstring>
#include <sstream>

#include "endless/host/error.hpp"

namespace endless
{

double Box::volume() const
{
    Eigen::Vector3d d = (max - min).cwiseMax(0.0);
    return d.x() * d.y() * d.z();
}

bool Box::contains(const Eigen::Vector3d &p) const
{
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
}

endless_model_f64_t Robot::model() const
{
    endless_model_f64_t m;
    std::memset(&m, 0, sizeof m);
    if (cables.size() < ENDLESS_MIN_CABLES || cables.size() > ENDLESS_MAX_CABLES) {
        std::ostringstream s;
        s << "cables: expected " << ENDLESS_MIN_CABLES << " to " << ENDLESS_MAX_CABLES
          << " cables, found " << cables.size();
        throw InputError(s.str());
    }
    m.m = static_cast<uint8_t>(cables.size());
    for (size_t i = 0; i < cables.size(); i++) {
        for (int k = 0; k < 3; k++) {
            m.base[i][k] = cables[i].base[k];
            m.platform[i][k] = cables[i].platform[k];
        }
        m.f_min[i] = cables[i].f_min;
        m.f_max[i] = cables[i].f_max;
        if (cables[i].pulley) {
            m.pulley[i] = 1;
            for (int k = 0; k < 3; k++) {
                m.pulley_axis[i][k] = cables[i].pulley_axis[k];
            }
            m.pulley_radius_m[i] = cables[i].pulley_radius_m;
        }
    }
    endless_model_fault_t fault;
    endless_status_t st = endless_model_validate_f64(&m, &fault);
    if (st != ENDLESS_OK) {
        std::ostringstream s;
        if (fault.cable >= 0) {
            s << "cables[" << fault.cable << "]";
            if (fault.field == ENDLESS_MODEL_FIELD_DUPLICATE) {
                s << ": same base and platform anchors as cables[" << fault.other << "]";
            } else {
                s << "." << endless_model_field_str(fault.field) << ": " << endless_status_str(st);
                if (fault.field == ENDLESS_MODEL_FIELD_F_MAX) {
                    s << " (expected f_min + 0.001 <= f_max <= " << ENDLESS_MODEL_MAX_FORCE_N
                      << " N)";
                } else if (fault.field == ENDLESS_MODEL_FIELD_BASE ||
                           fault.field == ENDLESS_MODEL_FIELD_PLATFORM) {
                    s << " (expected |x| <= " << ENDLESS_MODEL_MAX_COORD_M << " m)";
                }
            }
        } else {
            s << endless_model_field_str(fault.field) << ": " << endless_status_str(st);
        }
        throw InputError(s.str());
    }
    return m;
}

void Robot::set_force_limits(double f_min, double f_max)
{
    for (auto &c : cables) {
        c.f_min = f_min;
        c.f_max = f_max;
    }
}

void assign_buses(Robot &r)
{
    const size_t per_bus = 4;
    const size_t nbus = (r.cables.size() + per_bus - 1) / per_bus;
    r.buses.clear();
    for (size_t b = 0; b < nbus; b++) {
        CanBus bus;
        bus.name = "can" + std::to_string(b);
        r.buses.push_back(bus);
    }
    for (size_t i = 0; i < r.cables.size(); i++) {
        r.cables[i].winch.bus = static_cast<int>(i / per_bus);
        r.cables[i].winch.node = static_cast<int>(i % per_bus) + 1;
    }
}

void frame_from_base(Robot &r)
{
    r.frame.min = r.cables[0].base;
    r.frame.max = r.cables[0].base;
    for (const auto &c : r.cables) {
        r.frame.min = r.frame.min.cwiseMin(c.base);
        r.frame.max = r.frame.max.cwiseMax(c.base);
    }
}

namespace
{

void check_params(const ZParams &p)
{
    const double v[] = {p.rB, p.rP, p.HB, p.hB, p.HP, p.hP, p.f_min, p.f_max};
    for (double x : v) {
        if (!std::isfinite(x)) {
            throw InputError("robot parameters must be finite numbers");
        }
    }
    if (p.rB <= 0 || p.rP <= 0) {
        throw InputError("rB and rP must be > 0");
    }
    if (!(p.HB > p.hB && p.hB > 0)) {
        throw InputError("expected HB > hB > 0 (three base layers at HB, hB and 0)");
    }
    if (!(p.HP > p.hP && p.hP > 0)) {
        throw InputError("expected HP > hP > 0 (three platform layers at HP, hP and 0)");
    }
    if (!(p.f_min >= 0 && p.f_max > p.f_min)) {
        throw InputError("expected 0 <= fmin < fmax");
    }
}

Robot make_layers(const std::string &name, const std::vector<Eigen::Vector2d> &corners,
                  const ZParams &p)
{
    check_params(p);
    Robot r;
    r.name = name;
    const double zb[3] = {p.HB, p.hB, 0.0};
    const Eigen::Vector3d bp[3] = {{p.rP, 0, p.HP}, {0, 0, p.hP}, {0, 0, 0}};
    for (int layer = 0; layer < 3; layer++) {
        for (const auto &c : corners) {
            Cable cable;
            cable.base = Eigen::Vector3d(c.x(), c.y(), zb[layer]);
            cable.platform = bp[layer];
            cable.f_min = p.f_min;
            cable.f_max = p.f_max;
            r.cables.push_back(cable);
        }
    }
    assign_buses(r);
    frame_from_base(r);
    (void)r.model(); // validate
    return r;
}

} // namespace

Robot make_z9(const ZParams &p)
{
    const double s = std::sqrt(3.0) / 2.0;
    return make_layers("endless-z9", {{-p.rB / 2, s * p.rB}, {p.rB, 0.0}, {-p.rB / 2, -s * p.rB}},
                       p);
}

Robot make_z12(const ZParams &p)
{
    return make_layers("endless-z12", {{-p.rB, p.rB}, {p.rB, p.rB}, {p.rB, -p.rB}, {-p.rB, -p.rB}},
                       p);
}

Robot make_cube8(double f_min, double f_max)
{
    Robot r;
    r.name = "cube8";
    const double sx[4] = {1, 1, -1, -1};
    const double sy[4] = {1, -1, -1, 1};
    r.cables.resize(8);
    for (int c = 0; c < 4; c++) {
        r.cables[c].base = Eigen::Vector3d(2.0 * sx[c], 2.0 * sy[c], 3.0);
        r.cables[c].platform = Eigen::Vector3d(0.1 * sx[c], -0.1 * sy[c], 0.1);
        r.cables[4 + c].base = Eigen::Vector3d(2.0 * sx[c], 2.0 * sy[c], 0.0);
        r.cables[4 + c].platform = Eigen::Vector3d(-0.1 * sx[c], 0.1 * sy[c], -0.1);
    }
    r.set_force_limits(f_min, f_max);
    assign_buses(r);
    frame_from_base(r);
    (void)r.model();
    return r;
}

} // namespace endless
