// Per-tick costs of the hw layer: what the 1 kHz loop pays per instrument for reading a scripted
// device, guarding the sample and shaping the force; and the recording's write/read throughput.
#include <lapknot/hw/guard.hpp>
#include <lapknot/hw/recording.hpp>
#include <lapknot/hw/scripted.hpp>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <unistd.h>

namespace {

using namespace lapknot::hw;

const std::string kCircle = std::string(LAPKNOT_SOURCE_DIR) + "/data/trajectories/circle.json";

void BM_ScriptedRead(benchmark::State& state) {
  ScriptedDevice device(load_trajectory(kCircle));
  DeviceSample sample;
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(device.read(t, sample));
    t = t > 2.0 ? 0.0 : t + 1e-3;
  }
}
BENCHMARK(BM_ScriptedRead);

// The whole per-instrument tick of the hw layer: read, guard, shape, write.
void BM_GuardAndForceTick(benchmark::State& state) {
  ScriptedDevice device(load_trajectory(kCircle));
  SampleGuard guard(device.limits());
  ForceOutput output(device.limits());
  DeviceSample sample;
  ForceCommand desired;
  double t = 0.0;
  for (auto _ : state) {
    const ReadStatus status = device.read(t, sample);
    const GuardVerdict verdict = guard.check(status, sample, t);
    desired.tip_force_D = 100.0 * tip_position_D(sample);
    device.write(output.shape(desired, verdict.fault_active, 1e-3));
    t += 1e-3;
  }
}
BENCHMARK(BM_GuardAndForceTick);

RecordingHeader two_instruments() {
  RecordingHeader header;
  header.instruments = {{"left", "scripted", DeviceLimits{}}, {"right", "scripted", DeviceLimits{}}};
  return header;
}

// Two instruments per tick, flushed every 1000 ticks, to a temporary file.
void BM_RecordingWriteTick(benchmark::State& state) {
  const std::string path = std::filesystem::temp_directory_path() / ("lapknot_bench_" + std::to_string(getpid()) + ".lkrec");
  {
    RecordingWriter writer(path, two_instruments());
    const DeviceSample samples[2];
    const ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
    const ForceCommand forces[2];
    std::uint64_t tick = 0;
    for (auto _ : state) writer.write_tick(tick++, samples, statuses, forces);
  }
  state.SetBytesProcessed(state.iterations() * 203);
  std::filesystem::remove(path);
}
BENCHMARK(BM_RecordingWriteTick);

// Reading one minute of a two-instrument recording at 1 kHz.
void BM_RecordingReadMinute(benchmark::State& state) {
  const std::string path = std::filesystem::temp_directory_path() / ("lapknot_bench_read_" + std::to_string(getpid()) + ".lkrec");
  {
    RecordingWriter writer(path, two_instruments());
    const DeviceSample samples[2];
    const ReadStatus statuses[2] = {ReadStatus::ok, ReadStatus::ok};
    const ForceCommand forces[2];
    for (std::uint64_t tick = 0; tick < 60000; ++tick) writer.write_tick(tick, samples, statuses, forces);
  }
  for (auto _ : state) benchmark::DoNotOptimize(read_recording(path).ticks.size());
  state.SetBytesProcessed(state.iterations() * std::filesystem::file_size(path));
  std::filesystem::remove(path);
}
BENCHMARK(BM_RecordingReadMinute)->Unit(benchmark::kMillisecond);

}  // namespace
