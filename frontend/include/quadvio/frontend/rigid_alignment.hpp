#pragma once
// The book's stereo VO motion estimate (§7.1.4.3): the rigid point-set alignment and its RANSAC
// live in calib (calib/rigid_alignment.hpp, shared with the backend's moving start); the book's
// Euler angles (7.22)-(7.24) are the VO's own.
#include "quadvio/calib/rigid_alignment.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio::frontend {

using calib::alignPointSets;
using calib::ransacAlignPointSets;
using calib::RansacFit;
using calib::RansacOptions;
using calib::RigidFit;
using calib::RigidResidual;

/// The book's Euler angles of R = Rz(psi) Ry(theta) Rx(phi), (7.22)-(7.24): theta, then psi and
/// phi. Evident typo: the printed (7.22) has sqrt(r11^2 + r12^2), which is not |cos(theta)| in
/// general; the intended sqrt(r11^2 + r21^2) is used. Returned as (roll phi, pitch theta, yaw psi).
Vec3 bookEulerAngles(const Mat3& R);

}  // namespace quadvio::frontend
