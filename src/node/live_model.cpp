#include "kiwi_controller/node/live_model.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kiwi_controller {
namespace node {

double supportMargin_m(const std::vector<WheelParams>& wheels, const Eigen::Vector2d& p) {
  // Convex hull (monotone chain, counter-clockwise) of at most kMaxWheels contacts.
  std::vector<Eigen::Vector2d> pts;
  for (const WheelParams& w : wheels) pts.push_back(w.contact_m);
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0.0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0.0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k > 0 ? k - 1 : 0);
  if (hull.size() < 3) return -std::numeric_limits<double>::infinity();
  // Inside a convex polygon: the distance to the nearest edge line (all inward distances > 0).
  // Outside: the distance to the polygon, negated.
  double inside = std::numeric_limits<double>::infinity();
  double outside = std::numeric_limits<double>::infinity();
  bool is_inside = true;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const Eigen::Vector2d e = b - a;
    const double signed_distance = (e.x() * (p.y() - a.y()) - e.y() * (p.x() - a.x())) / e.norm();  // > 0: left = inside
    if (signed_distance < 0.0) is_inside = false;
    inside = std::min(inside, signed_distance);
    const double t = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    outside = std::min(outside, (a + t * e - p).norm());
  }
  return is_inside ? inside : -outside;
}

namespace {
std::string finiteField(const char* field, double v) {
  if (std::isfinite(v)) return {};
  return std::string("inertia.") + field + ": must be finite (got " + formatNumber(v, 6) + ")";
}
}  // namespace

std::string payloadFromFields(double m, const Eigen::Vector3d& com, double ixx, double ixy, double ixz, double iyy,
                              double iyz, double izz, RigidBody& out) {
  if (!std::isfinite(m) || m < 0.0) return "inertia.m: must be a finite number >= 0 (got " + formatNumber(m, 6) + ")";
  if (!com.allFinite()) return "inertia.com: must be finite";
  const std::pair<const char*, double> entries[] = {{"ixx", ixx}, {"ixy", ixy}, {"ixz", ixz},
                                                    {"iyy", iyy}, {"iyz", iyz}, {"izz", izz}};
  for (const auto& e : entries) {
    const std::string bad = finiteField(e.first, e.second);
    if (!bad.empty()) return bad;
  }
  RigidBody body;
  body.mass_kg = m;
  body.com_m = com;
  body.inertia_about_com_kgm2 << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
  if (m > 0.0) {
    const std::string bad = validateRigidBody(body, "inertia");
    if (!bad.empty()) return bad;
  }
  out = body;
  return {};
}

void ModelHandoff::publish() {
  slots_[back_].version = ++published_;
  back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & 3u;
}

const LiveModel* ModelHandoff::take() {
  if (!(middle_.load(std::memory_order_acquire) & kFresh)) return nullptr;
  front_ = middle_.exchange(front_, std::memory_order_acq_rel) & 3u;
  return &slots_[front_];
}

const LiveModel* applyModelHandoff(ModelHandoff& handoff, master::DriveController& controller, double now_s) {
  const LiveModel* next = handoff.take();
  if (!next) return nullptr;
  controller.setModel(next->model);
  controller.setSupportStop(!next->supported, now_s);
  return next;
}

LiveMassModel::LiveMassModel(const RobotParams& base, KinematicTree tree)
    : base_(base), tree_(std::move(tree)), q_(tree_.joint_names.size(), 0.0), workspace_(tree_) {
  for (const TreeLink& link : tree_.links) tree_has_mass_ = tree_has_mass_ || link.inertial.mass_kg > 0.0;
  base_body_.mass_kg = base.mass_kg;
  base_body_.com_m = base.cog_m;
  // Only I_z enters the limiter; equal moments keep the tensor physical.
  base_body_.inertia_about_com_kgm2 = Eigen::Matrix3d::Identity() * base.inertia_z_kgm2;
  const RobotModelResult built = buildRobotModel(base_);
  last_good_ = built.model;
  have_good_ = built.ok();
}

std::string LiveMassModel::applyJointStates(const std::vector<std::string>& names, const std::vector<double>& positions,
                                            bool& changed) {
  changed = false;
  if (names.size() != positions.size())
    return "joint_states: " + std::to_string(names.size()) + " names but " + std::to_string(positions.size()) +
           " positions";
  std::vector<std::string> known_names;
  std::vector<double> known_positions;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (std::find(tree_.joint_names.begin(), tree_.joint_names.end(), names[i]) == tree_.joint_names.end()) continue;
    known_names.push_back(names[i]);
    known_positions.push_back(positions[i]);
  }
  if (known_names.empty()) return {};
  std::vector<double> q = q_;
  const std::string error = kiwi_controller::applyJointStates(tree_, known_names, known_positions, q);
  if (!error.empty()) return error;
  changed = q != q_;
  q_ = q;
  return {};
}

std::string LiveMassModel::setPayload(const std::string& frame_id, const RigidBody& body_in_frame,
                                      const FrameResolver& resolve) {
  if (frame_id.empty()) return "header.frame_id: must not be empty (base_link or a tf frame)";
  if (body_in_frame.mass_kg == 0.0) {
    payloads_.erase(frame_id);
    return {};
  }
  const std::string bad = validateRigidBody(body_in_frame, "inertia");
  if (!bad.empty()) return bad;
  Payload p;
  p.body_in_frame = body_in_frame;
  std::string why;
  if (!resolve(frame_id, p.frame_in_base, why))
    return "header.frame_id: '" + frame_id + "' cannot be resolved to base_link (" + why + ")";
  if (!p.frame_in_base.matrix().allFinite()) return "header.frame_id: '" + frame_id + "' pose is not finite";
  if (payloads_.count(frame_id) == 0 && static_cast<int>(payloads_.size()) >= PayloadSet::kMaxPayloads)
    return "header.frame_id: '" + frame_id + "': at most " + std::to_string(PayloadSet::kMaxPayloads) + " payloads";
  payloads_[frame_id] = p;
  return {};
}

RigidBody LiveMassModel::whole(const FrameResolver& resolve) {
  RigidBody body = base_body_;
  if (tree_has_mass_) computeMassProperties(tree_, q_, workspace_, body);
  PayloadSet set;
  for (auto& entry : payloads_) {
    Eigen::Isometry3d pose;
    std::string why;
    if (resolve && resolve(entry.first, pose, why) && pose.matrix().allFinite()) entry.second.frame_in_base = pose;
    set.set(entry.first, entry.second.body_in_frame, entry.second.frame_in_base);
  }
  return set.addTo(body);
}

std::string LiveMassModel::fill(const RigidBody& whole, LiveModel& out) {
  out.whole = whole;
  RobotParams params = applyMassProperties(base_, whole);
  out.support_margin_m = supportMargin_m(params.wheels, params.cog_m.head<2>());
  out.supported = cogSupported(out.support_margin_m);
  std::string error;
  if (out.supported) {
    const RobotModelResult built = buildRobotModel(params);
    if (built.ok() && built.model.has_dynamics) {
      last_good_ = built.model;
      have_good_ = true;
    } else {
      error = built.ok() ? "the model has no dynamics" : built.error;
      out.supported = false;  // nothing safe to drive with: stop with the last good model
    }
  } else {
    error = "CoG (" + formatNumber(params.cog_m.x(), 4) + ", " + formatNumber(params.cog_m.y(), 4) +
            ") m is outside the support polygon (" + formatNumber(-out.support_margin_m, 4) + " m beyond its edge)";
  }
  out.model = last_good_;
  return error;
}

}  // namespace node
}  // namespace kiwi_controller
