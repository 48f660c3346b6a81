// A C++ controller shaped like a ROS 2 controller node (no ROS dependency): it owns the
// BlueROV2 solver, takes the state estimate from an odometry callback and runs one control
// period (RTI feedback, shift, new references, preparation) per timer call. `main` drives it
// around the figure-eight of `oc bench` with the same plant as the C example.
//
//   mpc_node [STEPS [--trace]]
//
// Build (docs/embedding.md):
//   cargo build --release -p oc-capi-lib
//   c++ -O2 -std=c++17 -I oc-capi/include oc-capi/examples/cpp/mpc_node.cpp
//       -L target/release -Wl,-rpath,$PWD/target/release -loc_capi -o mpc_node
// (one command).
#include "oc_bluerov2.h"  // and, through it, oc_common.h (beside it in oc-capi/include/)

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

namespace bluerov2 {

constexpr std::size_t kNx = OC_BLUEROV2_NX;
constexpr std::size_t kNu = OC_BLUEROV2_NU;
constexpr std::size_t kNp = OC_BLUEROV2_NP;
constexpr std::size_t kNy = OC_BLUEROV2_NY;
constexpr std::size_t kNyn = OC_BLUEROV2_NYN;

using State = std::array<double, kNx>;
using Wrench = std::array<double, kNu>;
using Output = std::array<double, kNy>;

// An oc call that failed, with the solver's message.
class SolverError : public std::runtime_error {
  public:
    SolverError(const std::string &what, int32_t code)
        : std::runtime_error(what + " (code " + std::to_string(code) + ")"), code_(code) {}
    int32_t code() const { return code_; }

  private:
    int32_t code_;
};

// The figure-eight with its velocity feed-forward (yaw 0).
Output FigureEight(double t) {
    const double w = 2.0 * M_PI / 40.0;
    const double s = std::sin(w * t), c = std::cos(w * t);
    Output y{};
    y[OC_BLUEROV2_Y_X] = 2.0 * s;
    y[OC_BLUEROV2_Y_Y] = 2.0 * s * c;
    y[OC_BLUEROV2_Y_Z] = 1.0;
    y[OC_BLUEROV2_Y_U] = 2.0 * w * c;
    y[OC_BLUEROV2_Y_V] = 2.0 * w * (c * c - s * s);
    return y;
}

// The node: parameters at construction (as ROS parameters), a state subscription
// (`OnOdometry`) and a timer callback (`OnTimer`) that publishes the wrench.
class MpcNode {
  public:
    struct Params {
        uint32_t horizon = 20;
        double period = 0.05;  // s: the timer period and the shooting interval
        std::array<double, kNx> q{300, 300, 150, 10, 10, 150, 10, 10, 10, 10, 10, 10};
        std::array<double, kNu> r{0.01, 0.01, 0.01, 0.005};
    };

    explicit MpcNode(const Params &params) : params_(params) {
        oc_config config;
        Check(oc_bluerov2_config_default(&config, params.horizon, params.period),
              "config_default");
        oc_bluerov2_solver *raw = nullptr;
        Check(oc_bluerov2_create(&config, &raw), "create");
        solver_.reset(raw);
        std::array<double, kNy * kNy> w{};
        std::array<double, kNyn * kNyn> wn{};
        for (std::size_t i = 0; i < kNx; ++i) {
            w[i * kNy + i] = params.q[i];
            wn[i * kNyn + i] = params.q[i];
        }
        for (std::size_t i = 0; i < kNu; ++i) {
            w[(kNx + i) * kNy + kNx + i] = params.r[i];
        }
        Check(oc_bluerov2_set_weight_all(solver_.get(), w.data(), w.size()), "set_weight_all");
        Check(oc_bluerov2_set_terminal_weight(solver_.get(), wn.data(), wn.size()),
              "set_terminal_weight");
        SetReferences(0.0);
        Check(oc_bluerov2_set_x0(solver_.get(), state_.data(), kNx), "set_x0");
        Check(oc_bluerov2_cold_start(solver_.get()), "cold_start");
        Check(oc_bluerov2_prepare(solver_.get()), "prepare");
    }

    // The state estimate (NED position, Euler angles, body velocities and rates).
    void OnOdometry(const State &x) { state_ = x; }

    // One control period at time t: feedback on the latest state, the wrench to publish, then
    // the preparation of the next period (shift and the references from t + period).
    Wrench OnTimer(double t) {
        const int32_t status = oc_bluerov2_feedback(solver_.get(), state_.data(), kNx);
        Check(status, "feedback");
        if (!oc_status_is_usable(status)) {
            throw SolverError("the RTI step was not taken", status);
        }
        Wrench u{};
        Check(oc_bluerov2_get_first_control(solver_.get(), u.data(), kNu), "get_first_control");
        Check(oc_bluerov2_shift(solver_.get()), "shift");
        SetReferences(t + params_.period);
        Check(oc_bluerov2_prepare(solver_.get()), "prepare");
        return u;
    }

    oc_stats Stats() {
        oc_stats stats;
        Check(oc_bluerov2_get_stats(solver_.get(), &stats), "get_stats");
        return stats;
    }

  private:
    struct Free {
        void operator()(oc_bluerov2_solver *s) const { oc_bluerov2_free(s); }
    };

    void Check(int32_t code, const char *what) const {
        if (code < 0) {
            throw SolverError(std::string(what) + ": " + oc_bluerov2_last_error(solver_.get()),
                              code);
        }
    }

    void SetReferences(double t0) {
        for (uint32_t k = 0; k < params_.horizon; ++k) {
            const Output y = FigureEight(t0 + k * params_.period);
            Check(oc_bluerov2_set_reference(solver_.get(), k, y.data(), kNy), "set_reference");
        }
        const Output y = FigureEight(t0 + params_.horizon * params_.period);
        Check(oc_bluerov2_set_terminal_reference(solver_.get(), y.data(), kNyn),
              "set_terminal_reference");
    }

    Params params_;
    State state_{};
    std::unique_ptr<oc_bluerov2_solver, Free> solver_;
};

// The vehicle: the model with 10 N along inertial x, y, z that the controller does not know.
State Plant(const State &x, const Wrench &u, double dt) {
    std::array<double, kNp> p;
    std::memcpy(p.data(), OC_BLUEROV2_PARAM_DEFAULTS, sizeof(double) * kNp);
    const double sphi = std::sin(x[3]), cphi = std::cos(x[3]);
    const double sth = std::sin(x[4]), cth = std::cos(x[4]);
    const double spsi = std::sin(x[5]), cpsi = std::cos(x[5]);
    const double r[3][3] = {
        {cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi},
        {spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi},
        {-sth, cth * sphi, cth * cphi},
    };
    const double f[3] = {10.0, 10.0, 10.0};
    double body[3];
    for (int j = 0; j < 3; ++j) {
        body[j] = r[0][j] * f[0] + r[1][j] * f[1] + r[2][j] * f[2];
    }
    p[OC_BLUEROV2_P_X_EXT] = body[0];
    p[OC_BLUEROV2_P_Y_EXT] = body[1];
    p[OC_BLUEROV2_P_Z_EXT] = body[2];
    State next{};
    const int32_t rc = oc_bluerov2_rk4_step(x.data(), kNx, u.data(), kNu, p.data(), kNp, dt, 4,
                                            next.data(), kNx);
    if (rc < 0) {
        throw SolverError(std::string("rk4_step: ") + oc_bluerov2_last_error(nullptr), rc);
    }
    return next;
}

}  // namespace bluerov2

int main(int argc, char **argv) {
    const int steps = argc > 1 ? std::atoi(argv[1]) : 800;
    const bool trace = argc > 2 && std::strcmp(argv[2], "--trace") == 0;
    try {
        bluerov2::MpcNode::Params params;
        bluerov2::MpcNode node(params);
        bluerov2::State x{};
        double sq_err = 0.0;
        for (int step = 0; step < steps; ++step) {
            const double t = step * params.period;
            node.OnOdometry(x);
            const bluerov2::Wrench u = node.OnTimer(t);
            x = bluerov2::Plant(x, u, params.period);
            const bluerov2::Output r = bluerov2::FigureEight(t + params.period);
            sq_err += std::pow(x[0] - r[0], 2) + std::pow(x[1] - r[1], 2) +
                      std::pow(x[2] - r[2], 2);
            if (trace) {
                std::printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                            t + params.period, x[0], x[1], x[2], u[0], u[1], u[2], u[3]);
            }
        }
        std::printf("# %d steps: position RMSE %.6f m, last RTI step %.4f ms\n", steps,
                    std::sqrt(sq_err / steps), node.Stats().time_total * 1e3);
    } catch (const bluerov2::SolverError &e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
