#include "hwall/sim/command_link.hpp"

namespace hwall::sim {

namespace {
// Sim time accumulates in steps of 1e-3 s; an arrival "at" a step's time must count.
constexpr double kTimeEpsilon_s = 1e-9;
}  // namespace

CommandLink::CommandLink(const CommandLinkConfig& config, std::uint64_t seed) : config_(config), rng_(seed) {}

void CommandLink::send(double now_s, const Eigen::Ref<const Eigen::VectorXd>& tau_Nm) {
  ++counters_.sent;
  // Both draws happen for every packet, so that the loss of one does not shift the delays
  // of the others (a change of loss_probability keeps the same jitter sequence).
  const double u_delay = std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
  const double u_loss = std::uniform_real_distribution<double>(0.0, 1.0)(rng_);
  if (u_loss < config_.loss_probability) {
    ++counters_.lost;
    return;
  }
  CommandPacket packet;
  packet.tau_Nm = tau_Nm;
  packet.sent_s = now_s;
  packet.arrives_s = now_s + config_.delay_min_s + u_delay * (config_.delay_max_s - config_.delay_min_s);
  in_flight_.push_back(std::move(packet));
}

bool CommandLink::receive(double now_s, CommandPacket& out) {
  bool found = false;
  for (auto it = in_flight_.begin(); it != in_flight_.end();) {
    if (it->arrives_s > now_s + kTimeEpsilon_s) {
      ++it;
      continue;
    }
    if (it->sent_s > last_delivered_sent_s_) {
      if (found) ++counters_.superseded;  // the one held so far is older than this one
      out = std::move(*it);
      last_delivered_sent_s_ = out.sent_s;
      found = true;
    } else {
      ++counters_.superseded;
    }
    it = in_flight_.erase(it);
  }
  if (found) ++counters_.delivered;
  return found;
}

}  // namespace hwall::sim
