// HapticController's behaviour pinned to a recording: tests/cpp/data/controller_golden_8b6a5ed.bin
// holds every call a closed-loop run made on the controller at commit 8b6a5ed (before
// update() was split into stages) and what the controller answered: start, 4 s of updates
// (state in, torque command, mode, fault and contact/arrived flags out), the targets between
// them and a fault reset. Replaying the same calls on today's controller must give the same
// answers, torques to 1e-9 N m: the refactoring changed no behaviour.
//
// The run (the DART rig of tests/cpp/test_haptic_controller.cpp, 1 kHz, default config but
// force_limit_N = 40 so that the yield stage acts): a static wall streamed at 100 Hz, the
// board arrives; a 4 kN/m hand presses 20 mm (HOLD, past the force limit: yield) and leaves
// (release, APPROACH); a door target, the board on the closed door, a 15 N push opens it, the
// release lets it close; a NONE target (IDLE), an unreachable wall (UNREACHABLE), a NaN
// target (rejected), a reachable wall sent once (APPROACH, then stale: IDLE); three NaN
// states (SAFE_STOP), good ones, the reset (IDLE); one state with time going back (SAFE_STOP
// then; since issue 11 that state is skipped, which the replay checks instead).
// States were stored in float32 and the expected answers computed from those rounded
// states, so the replay feeds exactly what the recorded controller saw.
//
// Answers regenerated once on purpose (issue 11: update() integrates the measured period,
// the momentum observer is our own on the tick's M, C, g, J): the old answers and the new
// differ by at most 2.3e-8 N m (in the door phase: the door's admittance integrates the
// periods of float64 stamps, which differ from tick_s by rounding, ~1e-16 s, and the stiff
// hold amplifies that), with every mode, fault and flag the same. Regenerated again on
// purpose (branch elastic): the delay-bounded damping acts on qdot - J^+ V_ref instead of a
// feed-forward D V_ref beside it, and effective_inertia_kg_m2 is 0.8 (was 0.15): torques
// differed by up to 11.9 N m, every mode, fault and flag the same. Regenerated again on purpose
// (branch door, session 10): the door closer's latch zone (DoorParams::closing_decel_mps2) slows
// the released door near its frame: torques differed by up to 5.69 N m (at 3.416 s, the door
// closing), every mode, fault and flag the same. Regenerate only for a
// change of the torques made on purpose, said in its commit:
//   HWALL_GOLDEN_REGENERATE=/tmp/new.bin build/tests/test_controller_golden; cp /tmp/new.bin tests/cpp/data/...
//
// File: "HWGOLD1\n", uint32 record count, then records (little-endian): a type byte, then
//   'B' start / 'S' update: float64 t_s, float32 q[7], qdot[7], tau_measured[7],
//        float64 tau_command[7] (zeros for 'B'), uint8 mode, uint8 fault, uint8 flags
//        (bit 0 in_contact, bit 1 board_arrived), all after the call;
//   'T' setTarget: float64 t_s, uint8 kind, uint32 id, float64 wall_yaw, int32 sample_index,
//        float64 contact[3], hinge[3], width, stiffness, damping;
//   'R' resetFault: uint8 its result.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "hwall/control/haptic_controller.hpp"
#include "hwall/map/map_file.hpp"
#include "hwall/model/robot_model.hpp"
// Heap allocations on the control thread's calls are counted while g_count_allocations is set.
#include "hwall/testing/count_allocations.hpp"

namespace {

using hwall::control::ControllerConfig;
using hwall::control::HapticController;
using hwall::control::HapticTarget;
using hwall::control::Mode;
using hwall::control::RobotState;

const std::string kTracePath = std::string(HWALL_SOURCE_DIR) + "/tests/cpp/data/controller_golden_8b6a5ed.bin";
constexpr int kJoints = 7;

class Reader {
 public:
  explicit Reader(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + path);
    bytes_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  template <class T>
  T get() {
    if (pos_ + sizeof(T) > bytes_.size()) throw std::runtime_error("golden trace truncated");
    T value;
    std::memcpy(&value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  Eigen::VectorXd floats(int n) {
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = get<float>();
    return v;
  }
  Eigen::Vector3d vector3() {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = get<double>();
    return v;
  }
  bool atEnd() const { return pos_ == bytes_.size(); }
  std::size_t position() const { return pos_; }
  // Overwrites bytes at `at` (the regeneration below writes the new answers into a copy).
  template <class T>
  void put(std::size_t at, const T& value) {
    std::memcpy(bytes_.data() + at, &value, sizeof(T));
  }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
  std::size_t pos_ = 0;
};

TEST(ControllerGolden, ReplayGivesTheRecordedTorquesAndModes) {
  const auto model = hwall::model::RobotModel::fromUrdfFile(std::string(HWALL_SOURCE_DIR) + "/description/hwall_rig.urdf");
  const auto map = std::make_shared<const hwall::map::ReachabilityLookup>(
      hwall::map::readMapFile(std::string(HWALL_SOURCE_DIR) + "/maps/iiwa7_board_roll_fixed.hwmap"));
  ControllerConfig config;
  config.force_limit_N = 40.0;
  HapticController controller(model, map, config);

  Reader in(kTracePath);
  Reader regenerated(kTracePath);
  Eigen::VectorXd controller_tau = Eigen::VectorXd::Zero(kJoints);
  g_allocations = 0;
  char magic[8];
  for (char& c : magic) c = in.get<char>();
  ASSERT_EQ(std::string(magic, 8), "HWGOLD1\n");
  const auto records = in.get<std::uint32_t>();
  int updates = 0, mode_mismatches = 0, flag_mismatches = 0;
  double worst_Nm = 0.0, worst_t_s = 0.0;
  std::set<Mode> modes;
  bool saw_yield = false;
  double last_t_s = -1e300;
  bool after_time_back = false;
  Eigen::VectorXd last_tau;
  for (std::uint32_t r = 0; r < records; ++r) {
    const char type = in.get<char>();
    if (type == 'B' || type == 'S') {
      RobotState s;
      s.t_s = in.get<double>();
      s.q_rad = in.floats(kJoints);
      s.qdot_rad_s = in.floats(kJoints);
      s.tau_measured_Nm = in.floats(kJoints);
      const std::size_t answers_at = in.position();
      Eigen::VectorXd expected(kJoints);
      for (int i = 0; i < kJoints; ++i) expected[i] = in.get<double>();
      const auto mode = static_cast<Mode>(in.get<std::uint8_t>());
      const auto fault = static_cast<hwall::control::Fault>(in.get<std::uint8_t>());
      const auto flags = in.get<std::uint8_t>();
      if (type == 'B') {
        controller.start(s);
      } else if (after_time_back || s.t_s <= last_t_s) {
        // Issue 11 changed this on purpose: the recording ends with one state whose time goes
        // back, then good ones. It was a SAFE_STOP; now that state is skipped (the last command
        // holds, kStateTimeRejected) and the good ones after it run on (state_time.hpp). From
        // there on the recorded answers are the old rule's: the new one is checked instead.
        const Eigen::VectorXd previous = controller.update(s).eval();
        if (!after_time_back) {
          EXPECT_EQ(controller.status().fault, hwall::control::Fault::kStateTimeRejected);
          EXPECT_EQ(previous, last_tau) << "a skipped state must hold the last command";
        }
        EXPECT_NE(controller.status().mode, Mode::kSafeStop) << "at t = " << s.t_s;
        after_time_back = true;
        ++updates;
        continue;
      } else {
        g_count_allocations = true;
        const Eigen::VectorXd& tau = controller.update(s);
        controller_tau = tau;  // same size: no allocation
        controller.noteUpdateWork(1e-5);
        g_count_allocations = false;
        ++updates;
        last_tau = tau;
        const double error_Nm = (tau - expected).cwiseAbs().maxCoeff();
        if (!(error_Nm <= worst_Nm)) {
          worst_Nm = error_Nm;
          worst_t_s = s.t_s;
        }
      }
      last_t_s = s.t_s;
      const auto& st = controller.status();
      if (type == 'S') {  // this controller's answers, for a regeneration
        for (int i = 0; i < kJoints; ++i) regenerated.put(answers_at + 8 * i, controller_tau[i]);
        regenerated.put(answers_at + 8 * kJoints, static_cast<std::uint8_t>(st.mode));
        regenerated.put(answers_at + 8 * kJoints + 1, static_cast<std::uint8_t>(st.fault));
        regenerated.put(answers_at + 8 * kJoints + 2,
                        static_cast<std::uint8_t>((st.in_contact ? 1 : 0) | (st.board_arrived ? 2 : 0)));
      }
      mode_mismatches += st.mode != mode || st.fault != fault;
      flag_mismatches += st.in_contact != bool(flags & 1) || st.board_arrived != bool(flags & 2);
      modes.insert(mode);
      saw_yield = saw_yield || (st.in_contact && st.wrench.normal_force_N > config.force_limit_N);
    } else if (type == 'T') {
      HapticTarget t;
      const double t_s = in.get<double>();
      t.kind = static_cast<hwall::control::TargetKind>(in.get<std::uint8_t>());
      t.target_id = in.get<std::uint32_t>();
      t.wall_yaw_rad = in.get<double>();
      t.sample_index = in.get<std::int32_t>();
      t.p_BaseContact_m = in.vector3();
      t.p_BaseHinge_m = in.vector3();
      t.door_width_m = in.get<double>();
      t.door_stiffness_N_per_m = in.get<double>();
      t.door_damping_Ns_per_m = in.get<double>();
      // The node's split: prepared off the control thread, applied on it.
      const hwall::control::PreparedTarget prepared = controller.prepareTarget(t);
      g_count_allocations = true;
      controller.applyTarget(prepared, t_s);
      g_count_allocations = false;
    } else if (type == 'R') {
      g_count_allocations = true;
      const bool reset = controller.resetFault();
      g_count_allocations = false;
      EXPECT_EQ(reset, bool(in.get<std::uint8_t>())) << "record " << r;
    } else {
      FAIL() << "unknown record type " << int(type) << " at record " << r;
    }
  }
  EXPECT_TRUE(in.atEnd());
  EXPECT_GT(updates, 3500);
  EXPECT_LE(worst_Nm, 1e-9) << "largest torque difference at t = " << worst_t_s << " s";
  EXPECT_EQ(mode_mismatches, 0);
  EXPECT_EQ(flag_mismatches, 0);
  // The recording exercises every mode and the yield (else the check above proves little).
  EXPECT_EQ(modes.size(), 6u);
  EXPECT_TRUE(saw_yield);
  // The control thread's calls (update, applyTarget, resetFault, noteUpdateWork) over every
  // mode, contact, yield, door, safe stop and reset: no heap allocation.
  EXPECT_EQ(g_allocations, 0) << "heap allocations on the control thread";
  std::printf("golden replay: %d updates, largest torque difference %.3g N m\n", updates, worst_Nm);
  // HWALL_GOLDEN_REGENERATE=path writes the trace with this controller's answers (same
  // inputs): only for a change of the torques made on purpose, explained in its commit.
  if (const char* path = std::getenv("HWALL_GOLDEN_REGENERATE")) {
    std::ofstream out(path, std::ios::binary);
    out.write(regenerated.bytes().data(), static_cast<std::streamsize>(regenerated.bytes().size()));
    std::printf("wrote the regenerated trace to %s\n", path);
  }
}

}  // namespace
