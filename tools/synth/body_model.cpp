#include "tools/synth/body_model.h"

#include <numbers>

namespace boothscan::synth {

std::string_view part_name(Part part) noexcept {
  static constexpr std::array<std::string_view, kPartCount> names = {
      "background",    "head",           "neck",        "torso",        "pelvis",    "upper_arm_left",
      "upper_arm_right", "forearm_left", "forearm_right", "hand_left",  "hand_right", "thigh_left",
      "thigh_right",   "shin_left",      "shin_right",  "foot_left",    "foot_right"};
  const auto i = static_cast<std::size_t>(part);
  return i < names.size() ? names[i] : std::string_view{};
}

Vec3 body_to_camera(Vec3 p_body, const Placement& placement) {
  // A half turn about x: body y up / z toward the camera become camera y down / z forward.
  return {p_body.x, placement.camera_height_m - p_body.y, placement.distance_m - p_body.z};
}

namespace {

// Places body-frame geometry into the camera frame for one pose.
struct BodyToCamera {
  Mat3 yaw;
  Vec3 offset;
  Placement placement;
  Mat3 rotation;  // camera-from-body rotation, for axes

  Vec3 point(Vec3 p) const { return body_to_camera(yaw * p + offset, placement); }
  Mat3 axes(const Mat3& body_axes) const { return rotation * body_axes; }
};

Primitive ellipsoid(Part part, Vec3 centre, Vec3 radii, const Mat3& body_axes, const BodyToCamera& t) {
  Primitive p;
  p.shape = Shape::Ellipsoid;
  p.part = part;
  p.a = t.point(centre);
  p.radii = radii;
  p.axes = t.axes(body_axes);
  p.tex_origin = p.a;
  p.tex_axes = p.axes;
  return p;
}

// `limb_axes` has its -y column along proximal -> distal.
Primitive capsule(Part part, Vec3 proximal, Vec3 distal, double radius, const Mat3& limb_axes,
                  const BodyToCamera& t) {
  Primitive p;
  p.shape = Shape::Capsule;
  p.part = part;
  p.a = t.point(proximal);
  p.b = t.point(distal);
  p.radius = radius;
  p.axes = t.axes(limb_axes);
  p.tex_origin = p.b;
  p.tex_axes = p.axes;
  return p;
}

}  // namespace

std::vector<Primitive> build_body(const BodyShape& shape, const BodyPose& pose, const Placement& placement) {
  // Canonical proportions are for a 1.75 m adult; lengths scale with height,
  // radii with height and girth.
  const double k = shape.height_m / 1.75;
  const double g = k * shape.girth;
  const auto P = [k](double x, double y, double z) { return Vec3{k * x, k * y, k * z}; };
  const Mat3 identity;

  BodyToCamera t;
  t.yaw = rot_y(deg_to_rad(pose.yaw_deg));
  t.offset = {pose.root_offset_m.x, 0, pose.root_offset_m.z};
  t.placement = placement;
  t.rotation = rot_x(std::numbers::pi) * t.yaw;

  std::vector<Primitive> out;
  out.reserve(18);
  out.push_back(ellipsoid(Part::Head, P(0, 1.645, 0.01), {0.075 * g, 0.105 * g, 0.095 * g}, identity, t));
  out.push_back(capsule(Part::Neck, P(0, 1.56, 0), P(0, 1.44, -0.01), 0.05 * g, identity, t));
  out.push_back(ellipsoid(Part::Torso, P(0, 1.22, 0), {0.165 * g, 0.27 * g, 0.11 * g}, identity, t));
  // The shoulder girdle: without it the arms hang off a narrowing ellipsoid top.
  {
    Primitive girdle = capsule(Part::Torso, P(-0.15, 1.40, -0.01), P(0.15, 1.40, -0.01), 0.065 * g,
                               rot_z(std::numbers::pi / 2), t);
    girdle.tex_axes = t.axes(identity);
    girdle.tex_origin = t.point(P(0, 1.22, 0));  // shares the torso's texture frame: one shirt
    out.push_back(girdle);
  }
  out.push_back(ellipsoid(Part::Pelvis, P(0, 0.93, 0), {0.17 * g, 0.13 * g, 0.11 * g}, identity, t));

  const ArmPose* arms[2] = {&pose.left, &pose.right};
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;  // person's left is +x
    const ArmPose& a = *arms[side];
    const Mat3 upper = rot_z(s * deg_to_rad(a.abduction_deg)) * rot_x(-deg_to_rad(a.flexion_deg)) *
                       rot_y(-s * deg_to_rad(a.rotation_deg));
    const Mat3 fore = upper * rot_x(-deg_to_rad(a.elbow_deg));
    const Vec3 down{0, -1, 0};
    const Vec3 shoulder = P(s * 0.19, 1.41, -0.01);
    const Vec3 elbow = shoulder + (0.29 * k) * (upper * down);
    const Vec3 wrist = elbow + (0.25 * k) * (fore * down);
    const Vec3 hand = wrist + (0.075 * k) * (fore * down);
    const Part up_part = side == 0 ? Part::UpperArmLeft : Part::UpperArmRight;
    const Part fore_part = side == 0 ? Part::ForearmLeft : Part::ForearmRight;
    const Part hand_part = side == 0 ? Part::HandLeft : Part::HandRight;
    out.push_back(capsule(up_part, shoulder, elbow, 0.045 * g, upper, t));
    out.push_back(capsule(fore_part, elbow, wrist, 0.037 * g, fore, t));
    // Hand: thin across the palm (local x), long along the forearm, wide along local z.
    out.push_back(ellipsoid(hand_part, hand, {0.022 * g, 0.08 * k, 0.045 * g}, fore, t));
  }
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    const Part thigh = side == 0 ? Part::ThighLeft : Part::ThighRight;
    const Part shin = side == 0 ? Part::ShinLeft : Part::ShinRight;
    const Part foot = side == 0 ? Part::FootLeft : Part::FootRight;
    out.push_back(capsule(thigh, P(s * 0.095, 0.90, 0), P(s * 0.10, 0.49, 0.01), 0.07 * g, identity, t));
    out.push_back(capsule(shin, P(s * 0.10, 0.49, 0.01), P(s * 0.10, 0.10, 0), 0.05 * g, identity, t));
    out.push_back(ellipsoid(foot, P(s * 0.10, 0.045, 0.05), {0.045 * g, 0.04 * k, 0.115 * k}, identity, t));
  }
  return out;
}

}  // namespace boothscan::synth
