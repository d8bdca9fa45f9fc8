// tools/synth/body_model.h — the articulated person: smooth closed primitives
// (ellipsoids and capsules) placed by proportions and a pose.
//
// Body frame (used by poses): origin on the floor midway between the feet,
// +x to the camera's right (the person's left: they face the camera), +y up,
// +z toward the camera, metres. Primitives are returned in the depth camera's
// frame (x right, y down, z forward, metres).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "tools/synth/vec.h"

namespace boothscan::synth {

// Part labels as written to truth/labels.png. 0 is everything that is not the
// person (the booth, or nothing). "left"/"right" are the person's own sides.
enum class Part : std::uint8_t {
  Background = 0,
  Head = 1,
  Neck = 2,
  Torso = 3,
  Pelvis = 4,
  UpperArmLeft = 5,
  UpperArmRight = 6,
  ForearmLeft = 7,
  ForearmRight = 8,
  HandLeft = 9,
  HandRight = 10,
  ThighLeft = 11,
  ThighRight = 12,
  ShinLeft = 13,
  ShinRight = 14,
  FootLeft = 15,
  FootRight = 16,
};
inline constexpr int kPartCount = 17;  // including Background

// "head", "upper_arm_left", ... ("background" for 0); "" for an unknown id.
std::string_view part_name(Part part) noexcept;

struct BodyShape {
  double height_m = 1.75;  // standing height; every length scales with it (valid 1.2..2.2)
  double girth = 1.0;      // multiplies every radius (valid 0.7..1.5)
};

// One arm's joint angles, degrees. All zero = hanging straight down beside the
// body. Abduction raises the arm sideways, flexion forwards; rotation turns the
// upper arm about its own axis inward (toward the belly); elbow bends the
// forearm forward from straight.
struct ArmPose {
  double abduction_deg = 0;
  double flexion_deg = 0;
  double rotation_deg = 0;
  double elbow_deg = 0;
};

struct BodyPose {
  Vec3 root_offset_m;    // body frame: x sideways, z toward the camera (y ignored)
  double yaw_deg = 0;    // turn about the vertical axis; positive turns the person's left side away
  ArmPose left, right;
};

// Where the person stands relative to the camera.
struct Placement {
  double distance_m = 2.2;       // camera to the body's vertical axis (valid 1.5..2.5)
  double camera_height_m = 0.92;  // camera above the floor, looking horizontally
};

enum class Shape : std::uint8_t { Ellipsoid, Capsule };

// One closed primitive in camera coordinates.
struct Primitive {
  Shape shape = Shape::Ellipsoid;
  Part part = Part::Background;
  // Ellipsoid: centre `a`, semi-axes `radii` along the columns of `axes`.
  // Capsule: segment a..b (a proximal), `radius`.
  Vec3 a, b;
  Vec3 radii;
  Mat3 axes;
  double radius = 0;
  // Texture frame: p_local = tex_axes^T (p - tex_origin), with local y along
  // the part toward its proximal end (limbs) or up (trunk, head), metres.
  Vec3 tex_origin;
  Mat3 tex_axes;
};

// The primitives of the body (every part 1..16 at least once; the torso also has
// a shoulder-girdle capsule). Deterministic order.
std::vector<Primitive> build_body(const BodyShape& shape, const BodyPose& pose, const Placement& placement);

// Camera-frame rotation and translation of the body frame with no pose
// (used for the booth: the floor is y = camera_height_m).
Vec3 body_to_camera(Vec3 p_body, const Placement& placement);

}  // namespace boothscan::synth
