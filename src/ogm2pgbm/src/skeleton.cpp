#include "ogm2pgbm/skeleton.h"

#include <opencv2/imgproc.hpp>
#include <vector>

namespace ogm2pgbm {

namespace {

// Neighbours P2..P9 clockwise from north (row - 1), as in Zhang & Suen (1984).
constexpr int kDx[8] = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr int kDy[8] = {-1, -1, 0, 1, 1, 1, 0, -1};

}  // namespace

cv::Mat1b Skeletonizer::thin(const cv::Mat1b& region) const {
  // Work on a copy padded by one background pixel so neighbour lookups need no bounds checks.
  const int w = region.cols + 2, h = region.rows + 2;
  std::vector<uint8_t> img(static_cast<size_t>(w) * h, 0);
  for (int y = 0; y < region.rows; ++y)
    for (int x = 0; x < region.cols; ++x) img[static_cast<size_t>(y + 1) * w + x + 1] = region(y, x) ? 1 : 0;
  int offs[8];
  for (int k = 0; k < 8; ++k) offs[k] = kDy[k] * w + kDx[k];

  // Initial work list: set pixels with a background neighbour (interior pixels cannot be removed).
  std::vector<int> work;
  std::vector<uint8_t> queued(img.size(), 0);
  for (int i = w; i < static_cast<int>(img.size()) - w; ++i) {
    if (!img[i]) continue;
    for (int k = 0; k < 8; ++k)
      if (!img[i + offs[k]]) {
        work.push_back(i);
        queued[i] = 1;
        break;
      }
  }

  auto deletable = [&](int i, int pass) {
    uint8_t p[8];
    int b = 0;
    for (int k = 0; k < 8; ++k) b += p[k] = img[i + offs[k]];
    if (b < 2 || b > 6) return false;
    int a = 0;
    for (int k = 0; k < 8; ++k) a += (!p[k] && p[(k + 1) % 8]);
    if (a != 1) return false;
    // p[0]=P2 (N), p[2]=P4 (E), p[4]=P6 (S), p[6]=P8 (W)
    if (pass == 0) return !(p[0] && p[2] && p[4]) && !(p[2] && p[4] && p[6]);
    return !(p[0] && p[2] && p[6]) && !(p[0] && p[4] && p[6]);
  };

  std::vector<int> removed, next;
  while (!work.empty()) {
    std::vector<int> changed;
    for (int pass = 0; pass < 2; ++pass) {
      removed.clear();
      for (int i : work)
        if (img[i] && deletable(i, pass)) removed.push_back(i);
      for (int i : removed) img[i] = 0;
      changed.insert(changed.end(), removed.begin(), removed.end());
      // Pixels next to this pass's deletions may become deletable in the second pass.
      if (pass == 0)
        for (int i : removed)
          for (int k = 0; k < 8; ++k) {
            const int j = i + offs[k];
            if (img[j] && !queued[j]) {
              queued[j] = 1;
              work.push_back(j);
            }
          }
    }
    // A pixel's verdict only changes when a neighbour changed: the next round examines only those.
    for (int i : work) queued[i] = 0;
    next.clear();
    for (int i : changed)
      for (int k = 0; k < 8; ++k) {
        const int j = i + offs[k];
        if (img[j] && !queued[j]) {
          queued[j] = 1;
          next.push_back(j);
        }
      }
    work.swap(next);
  }

  cv::Mat1b out(region.size(), uchar(0));
  for (int y = 0; y < region.rows; ++y)
    for (int x = 0; x < region.cols; ++x)
      if (img[static_cast<size_t>(y + 1) * w + x + 1]) out(y, x) = 255;

  // Every region keeps at least its most interior cell.
  cv::Mat labels;
  const int n = cv::connectedComponents(region, labels, 8, CV_32S);
  std::vector<char> has_skeleton(n, 0);
  for (int y = 0; y < region.rows; ++y)
    for (int x = 0; x < region.cols; ++x)
      if (out(y, x)) has_skeleton[labels.at<int>(y, x)] = 1;
  bool missing = false;
  for (int i = 1; i < n; ++i) missing |= !has_skeleton[i];
  if (missing) {
    cv::Mat1f dist;
    cv::distanceTransform(region, dist, cv::DIST_L2, 3);
    std::vector<float> best(n, -1.0f);
    std::vector<cv::Point> where(n);
    for (int y = 0; y < region.rows; ++y)
      for (int x = 0; x < region.cols; ++x) {
        const int l = labels.at<int>(y, x);
        if (l > 0 && !has_skeleton[l] && dist(y, x) > best[l]) {
          best[l] = dist(y, x);
          where[l] = cv::Point(x, y);
        }
      }
    for (int i = 1; i < n; ++i)
      if (!has_skeleton[i]) out(where[i]) = 255;
  }
  return out;
}

cv::Mat1b dilateWithin(const cv::Mat1b& skeleton, const cv::Mat1b& region, int radius) {
  if (radius <= 0) return skeleton.clone();
  cv::Mat1b grown;
  cv::dilate(skeleton, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1)));
  return grown & region;
}

}  // namespace ogm2pgbm
