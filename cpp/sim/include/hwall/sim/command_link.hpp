// The FRI-like command link between the controller and the simulated robot: each torque
// command sent at sim time t arrives at t + a delay drawn uniformly from [delay_min_s,
// delay_max_s] (jitter; seeded), or is lost (probability loss_probability; seeded). The
// robot uses the newest command (by send time) that has arrived: one that arrives after a
// newer one (reordered by the jitter) is discarded, as FRI's sequence counter makes the real
// controller do. What the robot does with an old or missing command (hold it, then stop) is
// RigWorld's: the link only says what has arrived by a given time.
//
// Plain state, no DART: RigWorld owns one (docs/simulator.md, "The command link").
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <deque>
#include <random>

namespace hwall::sim {

struct CommandLinkConfig {
  bool enabled = false;           // false: every command arrives at once (the ideal link)
  double delay_min_s = 0.001;     // each packet's delay, uniform in [min, max] (s)
  double delay_max_s = 0.002;
  double loss_probability = 0.0;  // each packet lost with this probability, in [0, 1)
};

struct CommandPacket {
  Eigen::VectorXd tau_Nm;  // as sent (RigWorld checks it on arrival)
  double sent_s = 0.0;
  double arrives_s = 0.0;
};

struct CommandLinkCounters {
  std::uint64_t sent = 0;
  std::uint64_t delivered = 0;   // arrived and newer than what the robot had: used
  std::uint64_t lost = 0;        // dropped by the link
  std::uint64_t superseded = 0;  // arrived, but a newer one was used (same step, or reordered by the jitter)
};

class CommandLink {
 public:
  CommandLink(const CommandLinkConfig& config, std::uint64_t seed);

  // A command sent at sim time now_s (ignored when lost).
  void send(double now_s, const Eigen::Ref<const Eigen::VectorXd>& tau_Nm);
  // The newest packet (by send time) that has arrived by now_s and is newer than the last
  // one returned; false when none. Older arrived packets are discarded.
  bool receive(double now_s, CommandPacket& out);
  // Forgets the packets in flight (a reset of the rig); the counters stay.
  void clear() { in_flight_.clear(); }
  const CommandLinkCounters& counters() const { return counters_; }

 private:
  CommandLinkConfig config_;
  std::mt19937_64 rng_;
  std::deque<CommandPacket> in_flight_;
  double last_delivered_sent_s_ = -1.0;
  CommandLinkCounters counters_;
};

}  // namespace hwall::sim
