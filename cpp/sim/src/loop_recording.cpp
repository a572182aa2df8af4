#include "hwall/sim/loop_recording.hpp"

#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace hwall::sim {

void LoopRecording::reserve(std::size_t ticks) {
  hwall::eval::StatusSeries& st = series_.status;
  for (auto* v : {&st.t_s, &st.normal_force_N, &st.normal_force_static_N, &st.panel_speed_mps, &st.door_angle_rad,
                  &st.door_displacement_m, &st.contact_time_s})
    v->reserve(ticks);
  for (auto* v : {&st.mode, &st.target_id, &st.reachable, &st.in_contact, &st.board_arrived, &status_sample_index_})
    v->reserve(ticks);
  for (auto* v : {&st.p_BasePanel_m, &st.p_BasePanelRef_m, &st.n_BasePanelRef, &status_n_panel_, &truth_f_panel_N_,
                  &series_.truth.p_BasePalm_m})
    v->reserve(ticks);
  series_.truth.t_s.reserve(ticks);
  series_.truth.f_normal_N.reserve(ticks);
  series_.truth.in_contact.reserve(ticks);
}

void LoopRecording::record(const ClosedLoop& loop) {
  const hwall::control::ControllerStatus& s = loop.status();
  const double t_s = loop.state().t_s;
  if (loop.targetSent()) {
    const hwall::control::HapticTarget& m = loop.sentTarget();
    hwall::eval::TargetSeries& tg = series_.target;
    tg.t_s.push_back(t_s);
    tg.kind.push_back(static_cast<std::int64_t>(m.kind));
    tg.target_id.push_back(m.target_id);
    tg.p_BaseContact_m.push_back(m.p_BaseContact_m);
    tg.door_stiffness_N_per_m.push_back(m.door_stiffness_N_per_m);
    tg.door_damping_Ns_per_m.push_back(m.door_damping_Ns_per_m);
    target_wall_yaw_rad_.push_back(m.wall_yaw_rad);
    target_sample_index_.push_back(m.sample_index);
    target_p_hinge_m_.push_back(m.p_BaseHinge_m);
    target_door_width_m_.push_back(m.door_width_m);
  }
  // The status as the controller node publishes it (controller_node.cpp, publishStatus).
  hwall::eval::StatusSeries& st = series_.status;
  st.t_s.push_back(t_s);
  st.mode.push_back(static_cast<std::int64_t>(s.mode));
  st.target_id.push_back(s.target_id);
  st.reachable.push_back(s.reachable ? 1 : 0);
  st.in_contact.push_back(s.in_contact ? 1 : 0);
  st.board_arrived.push_back(s.board_arrived ? 1 : 0);
  st.normal_force_N.push_back(s.wrench.normal_force_N);
  st.normal_force_static_N.push_back(s.wrench_static.normal_force_N);
  st.p_BasePanel_m.push_back(s.X_BasePanel.translation());
  st.p_BasePanelRef_m.push_back(s.X_BasePanelRef.translation());
  st.n_BasePanelRef.push_back(s.X_BasePanelRef.linear().col(2));
  st.panel_speed_mps.push_back(s.V_BasePanel.head<3>().norm());
  st.door_angle_rad.push_back(s.door_angle_rad);
  st.door_displacement_m.push_back(s.door_displacement_m);
  st.contact_time_s.push_back(s.contact_time_s);
  status_sample_index_.push_back(s.sample_index);
  status_n_panel_.push_back(s.X_BasePanel.linear().col(2));
  // The truth as the sim node publishes it on /hwall/sim/truth: the palm's force on the
  // board in panel axes; the push into the board is its -z.
  const LoopTruth& truth = loop.truth();
  hwall::eval::TruthSeries& tr = series_.truth;
  const Eigen::Vector3d f_Panel_N = truth.X_BasePanel.linear().transpose() * truth.f_Base_onBoard_N;
  tr.t_s.push_back(truth.t_s);
  tr.f_normal_N.push_back(-f_Panel_N.z());
  tr.in_contact.push_back(truth.palm_on_board ? 1 : 0);
  tr.p_BasePalm_m.push_back(truth.p_BasePalm_m);
  truth_f_panel_N_.push_back(f_Panel_N);
}

namespace {

class CsvFile {
 public:
  CsvFile(const std::filesystem::path& path, const char* header) : path_(path.string()) {
    file_ = std::fopen(path_.c_str(), "w");
    if (file_ == nullptr) throw std::runtime_error("LoopRecording: cannot write '" + path_ + "'");
    std::fprintf(file_, "%s\n", header);
  }
  ~CsvFile() {
    if (file_ != nullptr) std::fclose(file_);
  }
  CsvFile(const CsvFile&) = delete;
  CsvFile& operator=(const CsvFile&) = delete;
  void put(double v) { std::fprintf(file_, "%s%.17g", first_ ? "" : ",", v), first_ = false; }
  void put(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) put(v[i]);
  }
  void endRow() {
    std::fputc('\n', file_);
    first_ = true;
  }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  bool first_ = true;
};

}  // namespace

void LoopRecording::writeCsv(const std::string& dir) const {
  std::filesystem::create_directories(dir);
  const std::filesystem::path d(dir);
  // Columns in hwall_py.session.record.STREAMS order; seq numbers the rows from 1.
  {
    const hwall::eval::StatusSeries& st = series_.status;
    CsvFile f(d / "status.csv",
              "t_s,seq,mode,target_id,reachable,sample_index,normal_force_n,normal_force_static_n,in_contact,"
              "board_arrived,p_panel_m*3,n_panel*3,p_ref_m*3,n_ref*3,panel_speed_mps,door_angle_rad,"
              "door_displacement_m,contact_time_s");
    for (std::size_t i = 0; i < st.size(); ++i) {
      f.put(st.t_s[i]); f.put(static_cast<double>(i + 1)); f.put(static_cast<double>(st.mode[i]));
      f.put(static_cast<double>(st.target_id[i])); f.put(static_cast<double>(st.reachable[i]));
      f.put(static_cast<double>(status_sample_index_[i])); f.put(st.normal_force_N[i]); f.put(st.normal_force_static_N[i]);
      f.put(static_cast<double>(st.in_contact[i])); f.put(static_cast<double>(st.board_arrived[i]));
      f.put(st.p_BasePanel_m[i]); f.put(status_n_panel_[i]); f.put(st.p_BasePanelRef_m[i]); f.put(st.n_BasePanelRef[i]);
      f.put(st.panel_speed_mps[i]); f.put(st.door_angle_rad[i]); f.put(st.door_displacement_m[i]); f.put(st.contact_time_s[i]);
      f.endRow();
    }
  }
  {
    const hwall::eval::TruthSeries& tr = series_.truth;
    CsvFile f(d / "truth.csv", "t_s,seq,f_panel_n*3,p_palm_m*3,in_contact");
    for (std::size_t i = 0; i < tr.size(); ++i) {
      f.put(tr.t_s[i]); f.put(static_cast<double>(i + 1)); f.put(truth_f_panel_N_[i]); f.put(tr.p_BasePalm_m[i]);
      f.put(static_cast<double>(tr.in_contact[i]));
      f.endRow();
    }
  }
  {
    const hwall::eval::TargetSeries& tg = series_.target;
    CsvFile f(d / "target.csv",
              "t_s,seq,kind,target_id,wall_yaw_rad,sample_index,p_contact_m*3,p_hinge_m*3,door_width_m,door_k_n_per_m,"
              "door_b_n_s_per_m");
    for (std::size_t i = 0; i < tg.size(); ++i) {
      f.put(tg.t_s[i]); f.put(static_cast<double>(i + 1)); f.put(static_cast<double>(tg.kind[i]));
      f.put(static_cast<double>(tg.target_id[i])); f.put(target_wall_yaw_rad_[i]);
      f.put(static_cast<double>(target_sample_index_[i])); f.put(tg.p_BaseContact_m[i]); f.put(target_p_hinge_m_[i]);
      f.put(target_door_width_m_[i]); f.put(tg.door_stiffness_N_per_m[i]); f.put(tg.door_damping_Ns_per_m[i]);
      f.endRow();
    }
  }
}

hwall::eval::MetricsParams metricsParamsFor(const hwall::control::ControllerConfig& config) {
  hwall::eval::MetricsParams p;
  p.hold_mode = static_cast<std::int64_t>(hwall::control::Mode::kHold);
  p.door_mode = static_cast<std::int64_t>(hwall::control::Mode::kDoor);
  p.wall_kind = static_cast<std::int64_t>(hwall::control::TargetKind::kStaticWall);
  p.door_kind = static_cast<std::int64_t>(hwall::control::TargetKind::kDoor);
  p.contact_threshold_N = config.contact_threshold_N;
  return p;
}

}  // namespace hwall::sim
