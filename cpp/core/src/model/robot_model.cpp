#include "hwall/model/robot_model.hpp"

#include "hwall/model/urdf_to_kdl.hpp"

#include <console_bridge/console.h>
#include <kdl/tree.hpp>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

namespace hwall::model {
namespace {

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

// urdfdom reports why it rejects a document only through console_bridge. Collect those
// messages while parsing so the exception can say what is wrong. The handler is global
// state, hence the lock; parsing happens at start-up, never in a control loop.
class CollectingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!text_.empty()) text_ += "; ";
      text_ += text;
    }
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

urdf::ModelInterfaceSharedPtr parseUrdfCollectingErrors(const std::string& xml,
                                                        std::string& messages) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CollectingOutputHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    // Some urdfdom versions throw (e.g. on a bad number) instead of returning null.
    handler.log(e.what(), console_bridge::CONSOLE_BRIDGE_LOG_ERROR, nullptr, 0);
  }
  console_bridge::restorePreviousOutputHandler();
  messages = handler.text();
  return model;
}

std::vector<std::string> linkNames(const urdf::ModelInterface& urdf_model) {
  std::vector<std::string> names;
  names.reserve(urdf_model.links_.size());
  for (const auto& entry : urdf_model.links_) names.push_back(entry.first);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

RobotModel RobotModel::fromUrdfFile(const std::string& urdf_path, const std::string& base_frame,
                                    const std::string& tip_frame) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(urdf_path, ec)) {
    throw RobotModelError(RobotModelErrorKind::kFileNotFound,
                          "URDF file '" + urdf_path +
                              "' does not exist or is not a file (the rig's URDF is description/hwall_rig.urdf "
                              "in the repository; `python -m hwall_py.description -o FILE` writes one)");
  }
  std::ifstream in(urdf_path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) {
    throw RobotModelError(RobotModelErrorKind::kFileNotFound,
                          "URDF file '" + urdf_path + "' could not be read (permissions?)");
  }
  return fromUrdfString(text.str(), base_frame, tip_frame, "'" + urdf_path + "'");
}

RobotModel RobotModel::fromUrdfString(const std::string& urdf_xml, const std::string& base_frame,
                                      const std::string& tip_frame, const std::string& source_name) {
  std::string parser_messages;
  const urdf::ModelInterfaceSharedPtr urdf_model = parseUrdfCollectingErrors(urdf_xml, parser_messages);
  if (!urdf_model || !urdf_model->getRoot()) {
    throw RobotModelError(RobotModelErrorKind::kBadUrdf,
                          "could not parse URDF " + source_name + " (not well-formed XML or not a valid URDF)" +
                              (parser_messages.empty() ? std::string() : ": " + parser_messages));
  }

  for (const std::string* frame : {&base_frame, &tip_frame}) {
    if (!urdf_model->getLink(*frame)) {
      throw RobotModelError(RobotModelErrorKind::kMissingFrame,
                            "frame '" + *frame + "' is not a link of URDF " + source_name +
                                "; its links are: " + joinNames(linkNames(*urdf_model)));
    }
  }
  // The chain must run down the tree from base to tip: a chain through a common ancestor
  // would invert joints, which no caller wants from a "base" and a "tip".
  {
    urdf::LinkConstSharedPtr link = urdf_model->getLink(tip_frame);
    while (link && link->name != base_frame) link = link->getParent();
    if (!link) {
      throw RobotModelError(RobotModelErrorKind::kFrameNotBelowBase,
                            "tip frame '" + tip_frame + "' does not descend from base frame '" +
                                base_frame + "' in URDF " + source_name +
                                "; choose a base that is an ancestor of the tip");
    }
  }

  // The same text parses again inside kdlTreeFromUrdf (start-up only); urdfdom's model
  // above gave the error messages, the link names and the joint limits KDL does not hold.
  KDL::Tree tree;
  try {
    tree = kdlTreeFromUrdf(urdf_xml);
  } catch (const UrdfError& e) {
    throw RobotModelError(RobotModelErrorKind::kBadUrdf, "URDF " + source_name + ": " + e.what());
  }
  KDL::Chain chain;
  if (!tree.getChain(base_frame, tip_frame, chain)) {
    throw RobotModelError(RobotModelErrorKind::kBadUrdf, "KDL could not extract the chain '" + base_frame +
                                                             "' -> '" + tip_frame + "' from URDF " + source_name);
  }

  const int num_joints = static_cast<int>(chain.getNrOfJoints());
  if (num_joints < kMinJoints) {
    throw RobotModelError(RobotModelErrorKind::kTooFewJoints,
                          "the chain '" + base_frame + "' -> '" + tip_frame + "' in URDF " + source_name +
                              " has " + std::to_string(num_joints) + " moving joints; at least " +
                              std::to_string(kMinJoints) +
                              " are needed (choose a tip frame further out on the arm)");
  }

  RobotModel model;
  model.frame_names_.push_back(base_frame);
  model.limits_.lower_rad.resize(num_joints);
  model.limits_.upper_rad.resize(num_joints);
  model.limits_.velocity_rad_s.resize(num_joints);
  model.limits_.effort_Nm.resize(num_joints);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (unsigned int s = 0; s < chain.getNrOfSegments(); ++s) {
    const KDL::Segment& segment = chain.getSegment(s);
    model.frame_names_.push_back(segment.getName());
    if (segment.getJoint().getType() == KDL::Joint::Fixed) continue;
    const std::string& joint_name = segment.getJoint().getName();
    const urdf::JointConstSharedPtr joint = urdf_model->getJoint(joint_name);
    const int j = static_cast<int>(model.joint_names_.size());
    model.joint_names_.push_back(joint_name);
    const bool has_limits = joint && joint->limits;
    const bool continuous = joint && joint->type == urdf::Joint::CONTINUOUS;
    model.limits_.lower_rad[j] = (has_limits && !continuous) ? joint->limits->lower : -kInf;
    model.limits_.upper_rad[j] = (has_limits && !continuous) ? joint->limits->upper : kInf;
    // urdfdom reads a missing velocity/effort as 0, which here means "not stated".
    model.limits_.velocity_rad_s[j] = (has_limits && joint->limits->velocity > 0) ? joint->limits->velocity : kInf;
    model.limits_.effort_Nm[j] = (has_limits && joint->limits->effort > 0) ? joint->limits->effort : kInf;
  }
  model.chain_ = std::make_shared<const KDL::Chain>(std::move(chain));
  return model;
}

int RobotModel::frameIndex(const std::string& frame) const {
  const auto it = std::find(frame_names_.begin(), frame_names_.end(), frame);
  if (it == frame_names_.end()) {
    throw std::invalid_argument("frame '" + frame + "' is not on the chain '" + baseFrame() + "' -> '" +
                                tipFrame() + "'; the chain's frames are: " + joinNames(frame_names_));
  }
  return static_cast<int>(it - frame_names_.begin());
}

RobotData::RobotData(const RobotModel& model)
    : chain_(model.sharedChain()),
      fk_solver_(*chain_),
      jacobian_solver_(*chain_),
      q_(chain_->getNrOfJoints()),
      jacobian_(chain_->getNrOfJoints()) {}

void RobotData::load(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q_rad,
                     const char* caller) {
  if (chain_ != model.sharedChain()) {
    throw std::invalid_argument(std::string(caller) +
                                ": this RobotData was made for another RobotModel; make one with "
                                "RobotData(model) for each model");
  }
  if (q_rad.size() != model.numJoints()) {
    throw std::invalid_argument(std::string(caller) + ": q has " + std::to_string(q_rad.size()) +
                                " entries but the chain '" + model.baseFrame() + "' -> '" + model.tipFrame() +
                                "' has " + std::to_string(model.numJoints()) + " joints");
  }
  q_.data = q_rad;  // same size: no allocation
}

namespace {
Eigen::Isometry3d toEigen(const KDL::Frame& X) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.linear()(r, c) = X.M(r, c);
    out.translation()(r) = X.p(r);
  }
  return out;
}
}  // namespace

Eigen::Isometry3d frameForwardKinematics(const RobotModel& model, RobotData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& q_rad, int frame_index) {
  data.load(model, q_rad, "frameForwardKinematics");
  if (frame_index < 0 || frame_index >= static_cast<int>(model.frameNames().size())) {
    throw std::invalid_argument("frameForwardKinematics: frame index " + std::to_string(frame_index) +
                                " is outside 0.." + std::to_string(model.frameNames().size() - 1) +
                                "; get it from RobotModel::frameIndex()");
  }
  // Frame k is the tip of the first k segments (k = 0: the base itself).
  const int status = data.fk_solver_.JntToCart(data.q_, data.X_frame_, frame_index);
  if (status < 0) {
    throw std::runtime_error("frameForwardKinematics: KDL failed with error " + std::to_string(status));
  }
  return toEigen(data.X_frame_);
}

Eigen::Isometry3d frameForwardKinematics(const RobotModel& model, RobotData& data,
                                         const Eigen::Ref<const Eigen::VectorXd>& q_rad, const std::string& frame) {
  return frameForwardKinematics(model, data, q_rad, model.frameIndex(frame));
}

Eigen::Isometry3d forwardKinematics(const RobotModel& model, RobotData& data,
                                    const Eigen::Ref<const Eigen::VectorXd>& q_rad) {
  return frameForwardKinematics(model, data, q_rad, static_cast<int>(model.frameNames().size()) - 1);
}

const Eigen::Matrix<double, 6, Eigen::Dynamic>& tipJacobian(const RobotModel& model, RobotData& data,
                                                            const Eigen::Ref<const Eigen::VectorXd>& q_rad) {
  data.load(model, q_rad, "tipJacobian");
  const int status = data.jacobian_solver_.JntToJac(data.q_, data.jacobian_);
  if (status < 0) {
    throw std::runtime_error("tipJacobian: KDL failed with error " + std::to_string(status));
  }
  return data.jacobian_.data;
}

}  // namespace hwall::model
