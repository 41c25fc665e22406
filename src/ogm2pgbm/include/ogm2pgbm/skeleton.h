// Thins free space to its skeleton (medial lines), keeping every connected region connected.
#pragma once

#include <opencv2/core.hpp>

namespace ogm2pgbm {

// Zhang-Suen thinning driven by a work list of changed pixels, so the cost is linear in the image
// rather than (iterations x pixels). Topology-preserving for 8-connectivity; a region that thinning would
// erase entirely (a 2 x 2 block) keeps its most interior cell, so every room keeps a skeleton.
class Skeletonizer {
 public:
  // `region`: 255 = free. Returns a mask (255 = skeleton) of the same size.
  cv::Mat1b thin(const cv::Mat1b& region) const;
};

// Grows a skeleton by `radius` cells (8-neighbourhood), staying inside `region`: repairs diagonal
// contacts so the coverage planner sees one connected band per region.
cv::Mat1b dilateWithin(const cv::Mat1b& skeleton, const cv::Mat1b& region, int radius);

}  // namespace ogm2pgbm
