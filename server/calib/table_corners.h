// A camera registered to the table from the image of the playing surface's four corners: what a
// coach with one phone camera can give (click the corners once). The corners are given in order
// around the table: one long side from left to right as the camera sees it, then the other
// long side from right to left. The table frame follows (CONTRACTS.md): the first side is
// y = -0.7625 m, x runs along it from -1.37 m to +1.37 m, z up.
//
// Without a calibrated focal length it is estimated from the corners' homography (square
// pixels, principal point at the image centre, no distortion): the two table axes must come out
// orthogonal and of equal scale. The pose then comes from the four points (IPPE).
#pragma once

#include <Eigen/Core>
#include <array>

#include "core/camera.h"
#include "core/status.h"

namespace ttv::calib {

using TableCornerPixels = std::array<Eigen::Vector2d, 4>;

// The table's corners in the table frame, in the order above.
std::array<Eigen::Vector3d, 4> TableCornersInTable();

// `camera`'s pose (and, with estimate_focal, fx = fy and the principal point at the image
// centre, no distortion) from the corners. Fails when the corners are not a table seen from
// above (crossed, outside the image, no positive focal length) and names why. `rms_px` gets the
// corners' reprojection RMS.
Result<CameraModel> RegisterTableFromCorners(const CameraModel& camera, const TableCornerPixels& corners,
                                             bool estimate_focal, double* rms_px = nullptr);

}  // namespace ttv::calib
