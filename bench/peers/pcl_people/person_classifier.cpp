// PCL's HOG + linear SVM person classifier (pcl::people::PersonClassifier) scored on given
// windows, for `groundstation bench people3d --hog-compare`.
// Usage: pcl_person_classifier SVM.yaml < requests
// Requests, one a line:
//   image PATH       binary PPM (P6, 8 bit RGB); the image the next windows are cut from
//   window H XC YC   person height H pixels, centred at (XC, YC): PersonClassifier::evaluate
// Prints one line per window: "CONFIDENCE MS" (the SVM confidence, nan when H <= 0, and the
// milliseconds evaluate() took: crop, resize, PCL's HOG and the dot product).
#include <pcl/people/person_classifier.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

using Image = pcl::PointCloud<pcl::RGB>;

// Reads a binary 8-bit PPM into an organised RGB cloud; nullptr when it is not one.
static Image::Ptr read_ppm(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  int w = 0, h = 0, maxval = 0;
  if (!(f >> magic >> w >> h >> maxval) || magic != "P6" || maxval != 255 || w <= 0 || h <= 0)
    return nullptr;
  f.get();  // the single whitespace byte before the pixels
  std::string px(size_t(w) * h * 3, '\0');
  if (!f.read(&px[0], px.size())) return nullptr;
  Image::Ptr img(new Image(w, h));
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    auto& p = (*img)[i];
    p.r = std::uint8_t(px[i * 3]);
    p.g = std::uint8_t(px[i * 3 + 1]);
    p.b = std::uint8_t(px[i * 3 + 2]);
    p.a = 255;
  }
  return img;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s SVM.yaml < requests\n", argv[0]);
    return 2;
  }
  pcl::people::PersonClassifier<pcl::RGB> classifier;
  if (!classifier.loadSVMFromFile(argv[1])) {
    std::fprintf(stderr, "cannot load SVM %s\n", argv[1]);
    return 1;
  }
  Image::Ptr img;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd;
    if (!(in >> cmd)) continue;
    if (cmd == "image") {
      std::string path;
      in >> path;
      img = read_ppm(path);
      if (!img) {
        std::fprintf(stderr, "cannot read PPM %s\n", path.c_str());
        return 1;
      }
    } else if (cmd == "window") {
      float h = 0, xc = 0, yc = 0;
      if (!(in >> h >> xc >> yc) || !img) {
        std::fprintf(stderr, "bad window request (or no image yet): %s\n", line.c_str());
        return 1;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const double conf = classifier.evaluate(h, xc, yc, img);
      const auto t1 = std::chrono::steady_clock::now();
      std::printf("%.6f %.6f\n", conf, std::chrono::duration<double, std::milli>(t1 - t0).count());
    } else {
      std::fprintf(stderr, "unknown request: %s\n", line.c_str());
      return 1;
    }
  }
  return 0;
}
