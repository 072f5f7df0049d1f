// The figures: each is written, is a PNG of the requested size, and is not blank.
#include "cli/figures.h"

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <map>

#include "core/base/error.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

namespace fs = std::filesystem;

struct PngStatistics {
  int width = 0, height = 0;
  size_t colours = 0;           // distinct RGB values
  double non_background = 0.0;  // share of pixels unlike the most common colour
};

PngStatistics ReadPng(const fs::path& path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str()))
    throw std::runtime_error("not a PNG: " + path.string());
  image.format = PNG_FORMAT_RGB;
  std::vector<png_byte> pixels(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr))
    throw std::runtime_error("cannot decode " + path.string());
  PngStatistics st;
  st.width = static_cast<int>(image.width);
  st.height = static_cast<int>(image.height);
  std::map<uint32_t, size_t> histogram;
  for (size_t i = 0; i + 2 < pixels.size(); i += 3)
    ++histogram[(uint32_t{pixels[i]} << 16) | (uint32_t{pixels[i + 1]} << 8) | pixels[i + 2]];
  size_t most = 0;
  for (const auto& [colour, count] : histogram) most = std::max(most, count);
  st.colours = histogram.size();
  st.non_background = 1.0 - static_cast<double>(most) / (st.width * st.height);
  return st;
}

class FiguresTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("lyap_figures_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(FiguresTest, FourNonBlankPngsOfTheRequestedSize) {
  const Model model = testing::LinearLqrModel();
  CertifiedRegion region;
  region.verified = true;
  region.rho = 0.5 / testing::RiccatiP(model)
                         .inverse()
                         .diagonal()
                         .maxCoeff();  // half the largest level inside [-1, 1]^2
  region.description = "test region";
  region.counterexamples = {Vec::Constant(2, 0.5)};
  Mat starts(2, 3);
  starts << 0.3, -0.2, 0.1, 0.1, 0.2, -0.3;
  const auto trajectories = Simulator().SimulateMany(model.closed_loop(), starts);
  FigureOptions options;
  options.width = 640;
  options.height = 480;
  options.resolution = 81;
  const auto files = WriteFigures(model, region, trajectories, options, dir_);
  ASSERT_EQ(files.size(), 4u);
  for (const auto& f : files) {
    ASSERT_TRUE(fs::exists(f)) << f;
    const PngStatistics st = ReadPng(f);
    EXPECT_EQ(st.width, 640) << f;
    EXPECT_EQ(st.height, 480) << f;
    EXPECT_GT(st.colours, 30u) << f;          // a plot, not a flat image
    EXPECT_GT(st.non_background, 0.04) << f;  // something drawn on the background
  }
  // The colour maps fill most of the frame.
  EXPECT_GT(ReadPng(dir_ / "figure_v.png").non_background, 0.3);
  EXPECT_GT(ReadPng(dir_ / "figure_vdot.png").colours, 200u);
  // No temporary files are left beside the figures.
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().extension(), ".png") << entry.path();
}

// n > 2: the maps are a slice through the chosen point, the trajectories projected onto it.
TEST_F(FiguresTest, SliceOfAThreeStateModel) {
  Mat A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, 0, 1, 1, -2, -2;
  B << 0, 0, 1;
  const Problem p = Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, 1e3));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(3, 3), Mat::Identity(1, 1));
  const Model model(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
                    std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star));
  Mat starts(3, 2);
  starts << 0.2, -0.3, 0.1, 0.2, 0.3, -0.1;
  const auto trajectories = Simulator().SimulateMany(model.closed_loop(), starts);
  FigureOptions options;
  options.width = 400;
  options.height = 300;
  options.resolution = 41;
  options.slice_x = 2;
  options.slice_y = 0;
  options.slice_at = (Vec(3) << 0.0, 0.25, 0.0).finished();
  CertifiedRegion region;
  region.verified = true;
  region.rho = 0.1;
  region.description = "test";
  for (const auto& f : WriteFigures(model, region, trajectories, options, dir_)) {
    const PngStatistics st = ReadPng(f);
    EXPECT_EQ(st.width, 400) << f;
    EXPECT_GT(st.colours, 30u) << f;
  }
  options.slice_at = Vec::Zero(2);
  EXPECT_THROW(WriteFigures(model, region, trajectories, options, dir_), InputError);
}

TEST_F(FiguresTest, BadOptionsAndCertificates) {
  const Model model = testing::LinearLqrModel();
  FigureOptions o;
  o.slice_y = 0;
  EXPECT_THROW(WriteFigures(model, {}, {}, o, dir_), InputError);
  o = {};
  o.width = 10;
  EXPECT_THROW(WriteFigures(model, {}, {}, o, dir_), InputError);
  EXPECT_THROW(WriteFigures(model, {}, {}, FigureOptions{}, dir_ / "missing"), InputError);
  EXPECT_THROW(CertifiedRegionFromJson(nlohmann::json::parse(R"({"rho": 1})")), InputError);
  const CertifiedRegion r = CertifiedRegionFromJson(nlohmann::json::parse(
      R"({"verified": true, "rho": 2.5, "verifier": "grid", "spacing": 0.01, "points_checked": 40401,
          "counterexamples_sample": [[0.1, 0.2]]})"));
  EXPECT_TRUE(r.verified);
  EXPECT_EQ(r.rho, 2.5);
  ASSERT_EQ(r.counterexamples.size(), 1u);
  EXPECT_EQ(r.counterexamples[0][1], 0.2);
  EXPECT_NE(r.description.find("not a proof between points"), std::string::npos);
}

}  // namespace
}  // namespace lyap
