// PCL's ground-based RGB-D people detector (Munaro et al.), timed per frame on one thread.
// Usage: pcl_people_bench DIR a,b,c,d fx,fy,cx,cy SVM.yaml
// Reads DIR/*.pcd (organised XYZRGBA) in name order, prints one JSON object.
#include <pcl/io/pcd_io.h>
#include <pcl/people/ground_based_people_detection_app.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using PointT = pcl::PointXYZRGBA;

// The thesis / PCL sample defaults.
constexpr float kVoxel = 0.06f;
constexpr float kMinHeight = 1.3f, kMaxHeight = 2.3f, kMinWidth = 0.1f, kMaxWidth = 8.0f;
constexpr float kMinConfidence = -1.5f;

static std::vector<float> parse_list(const std::string& s) {
  std::vector<float> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stof(item));
  return v;
}

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s DIR a,b,c,d fx,fy,cx,cy SVM.yaml\n", argv[0]);
    return 2;
  }
  const auto g = parse_list(argv[2]);
  const auto k = parse_list(argv[3]);
  if (g.size() != 4 || k.size() != 4) {
    std::fprintf(stderr, "ground needs 4 values, intrinsics 4\n");
    return 2;
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.path().extension() == ".pcd") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<pcl::PointCloud<PointT>::Ptr> clouds;
  for (const auto& f : files) {
    pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
    if (pcl::io::loadPCDFile<PointT>(f, *c) < 0) {
      std::fprintf(stderr, "cannot read %s\n", f.c_str());
      return 1;
    }
    clouds.push_back(c);
  }
  pcl::people::PersonClassifier<pcl::RGB> classifier;
  if (!classifier.loadSVMFromFile(argv[4])) {
    std::fprintf(stderr, "cannot load SVM %s\n", argv[4]);
    return 1;
  }
  Eigen::Matrix3f K;
  K << k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1;
  pcl::people::GroundBasedPeopleDetectionApp<PointT> app;
  app.setVoxelSize(kVoxel);
  app.setIntrinsics(K);
  app.setClassifier(classifier);
  app.setPersonClusterLimits(kMinHeight, kMaxHeight, kMinWidth, kMaxWidth);
  Eigen::VectorXf ground(4);
  ground << g[0], g[1], g[2], g[3];
  std::vector<double> ms;
  size_t people = 0;
  for (auto& c : clouds) {
    std::vector<pcl::people::PersonCluster<PointT>> clusters;
    app.setInputCloud(c);
    app.setGround(ground);
    const auto t0 = std::chrono::steady_clock::now();
    app.compute(clusters);
    const auto t1 = std::chrono::steady_clock::now();
    ground = app.getGround();  // the app re-estimates the floor each frame, as in PCL's sample
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    for (const auto& p : clusters)
      if (p.getPersonConfidence() > kMinConfidence) ++people;
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  double mean = 0;
  for (double v : ms) mean += v;
  mean /= std::max<size_t>(ms.size(), 1);
  auto pct = [&](double q) { return sorted.empty() ? 0.0 : sorted[size_t((sorted.size() - 1) * q + 0.5)]; };
  std::printf(
      "{\"ms_per_frame\": {\"mean\": %.4f, \"p50\": %.4f, \"p95\": %.4f, \"frames\": %zu}, "
      "\"people_per_frame\": %.4f}\n",
      mean, pct(0.5), pct(0.95), ms.size(), double(people) / std::max<size_t>(ms.size(), 1));
  return 0;
}
