// Knot classification of a simulator-sized thread: the goal is at most 200 us for 120 nodes on one
// core, so that an attempt can be followed at 100 Hz beside the physics loop (docs/knots.md).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>

#include "lapknot/topology/knot_classify.hpp"
#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/topology/knot_strands.hpp"
#include "lapknot/topology/knot_throws.hpp"

namespace {

using lapknot::topology::LineLayout;

std::vector<Eigen::Vector3d> right_throw() { return lapknot::topology::torus_knot(2, 3, 60); }
std::vector<Eigen::Vector3d> left_throw() { return lapknot::topology::mirror_image(right_throw()); }
std::vector<Eigen::Vector3d> double_throw() {
  return lapknot::topology::mirror_image(lapknot::topology::strand_polyline(lapknot::topology::rational_knot_word({3, 2}), 5));
}

// A thread of 120 nodes, 0.3 m long like a 3-0 suture, with the knot in `nodes_per_throw` nodes
// per throw, turned off the axes.
std::vector<Eigen::Vector3d> thread(const std::vector<std::vector<Eigen::Vector3d>>& throws, int nodes_per_throw) {
  auto points = lapknot::topology::tied_along_line(throws, LineLayout{120, nodes_per_throw, 3.0});
  double length = 0;
  for (std::size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  for (auto& p : points) p = turn * p * (0.3 / length);
  return points;
}

void run(benchmark::State& state, const std::vector<Eigen::Vector3d>& points, const std::string& expected) {
  for (auto _ : state) {
    const auto report = lapknot::topology::classify_knot(points);
    benchmark::DoNotOptimize(report.crossings);
    if (to_string(report.type) != expected) state.SkipWithError(("classified as " + std::string(to_string(report.type))).c_str());
  }
}

void BM_KnotClassifySquare120(benchmark::State& state) {
  run(state, thread({right_throw(), left_throw()}, static_cast<int>(state.range(0))), "square");
}
BENCHMARK(BM_KnotClassifySquare120)->Arg(10)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);

void BM_KnotClassifySurgeon120(benchmark::State& state) {
  run(state, thread({double_throw(), left_throw()}, 20), "surgeon");
}
BENCHMARK(BM_KnotClassifySurgeon120)->Unit(benchmark::kMicrosecond);

void BM_KnotClassifyFls120(benchmark::State& state) {
  run(state, thread({double_throw(), left_throw(), right_throw()}, 20), "fls-intracorporeal");
}
BENCHMARK(BM_KnotClassifyFls120)->Unit(benchmark::kMicrosecond);

void BM_KnotClassifyStraight120(benchmark::State& state) {
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k < 120; ++k) line.emplace_back(0.0025 * k, 0.001 * std::sin(0.2 * k), 0.0);
  run(state, line, "unknot");
}
BENCHMARK(BM_KnotClassifyStraight120)->Unit(benchmark::kMicrosecond);

void BM_KnotClassifyTangledUnknot200(benchmark::State& state) {
  run(state, lapknot::topology::tangled_unknot(200, 1), "unknot");
}
BENCHMARK(BM_KnotClassifyTangledUnknot200)->Unit(benchmark::kMicrosecond);

}  // namespace
