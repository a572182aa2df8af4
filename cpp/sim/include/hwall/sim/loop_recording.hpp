// A closed-loop run (ClosedLoop) recorded as the session report records the demo: the
// controller's status (here every tick), the simulator's truth and the target messages, as
// the touch metrics' series (hwall/eval/touch_metrics.hpp). The benchmark computes its touch
// figures from it, and writeCsv() saves it in the columns of hwall_py.session.record.STREAMS
// so that the report can analyse the very same run (tests/python/test_session_report.py).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "hwall/eval/touch_metrics.hpp"
#include "hwall/sim/closed_loop.hpp"

namespace hwall::sim {

class LoopRecording {
 public:
  // Appends the state after loop's last tick: its status, its truth and, when the tick passed
  // the streamed target to the controller, that target message.
  void record(const ClosedLoop& loop);
  void reserve(std::size_t ticks);

  const hwall::eval::SessionSeries& series() const { return series_; }
  // Writes status.csv, truth.csv and target.csv into `dir` (created if missing): a header
  // line with the column names, one row per message, values with 17 significant digits (the
  // doubles exactly). Throws std::runtime_error if a file cannot be written.
  void writeCsv(const std::string& dir) const;

 private:
  hwall::eval::SessionSeries series_;
  // The recording's columns that the metrics do not read.
  std::vector<std::int64_t> status_sample_index_;
  std::vector<Eigen::Vector3d> status_n_panel_;
  std::vector<Eigen::Vector3d> truth_f_panel_N_;
  std::vector<double> target_wall_yaw_rad_;
  std::vector<std::int64_t> target_sample_index_;
  std::vector<Eigen::Vector3d> target_p_hinge_m_;
  std::vector<double> target_door_width_m_;
};

// The metric parameters for the controller's config (its contact threshold) and the
// controller's mode and target-kind values.
hwall::eval::MetricsParams metricsParamsFor(const hwall::control::ControllerConfig& config);

}  // namespace hwall::sim
