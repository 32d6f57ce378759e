// Replay of a recorded instrument stream (see replay.hpp).
#include <lapknot/common/error.hpp>
#include <lapknot/hw/replay.hpp>

#include <charconv>

namespace lapknot::hw {

namespace {

std::size_t pick_stream(const Recording& recording, const std::string& path, const std::string& stream,
                        const std::string& field) {
  const auto& instruments = recording.header.instruments;
  std::string names;
  for (const auto& instrument : instruments) names += (names.empty() ? "" : ", ") + instrument.name;
  if (stream.empty()) {
    if (instruments.size() == 1) return 0;
    throw InputError("command line", field,
                     "recording " + path + " holds several instruments (" + names + "); pick one with replay:" + path + "#NAME");
  }
  for (std::size_t i = 0; i < instruments.size(); ++i) {
    if (instruments[i].name == stream) return i;
  }
  std::size_t index = 0;
  const auto [end, error] = std::from_chars(stream.data(), stream.data() + stream.size(), index);
  if (error == std::errc() && end == stream.data() + stream.size() && index < instruments.size()) return index;
  throw InputError("command line", field,
                   "recording " + path + " has no instrument '" + stream + "'; it holds: " + names + " (or an index 0.." +
                       std::to_string(instruments.size() - 1) + ")");
}

}  // namespace

ReplayDevice::ReplayDevice(const std::string& path, const std::string& stream, const std::string& field)
    : recording_(std::make_shared<const Recording>(read_recording(path))) {
  instrument_ = pick_stream(*recording_, path, stream, field);
}

ReplayDevice::ReplayDevice(std::shared_ptr<const Recording> recording, std::size_t instrument)
    : recording_(std::move(recording)), instrument_(instrument) {
  if (instrument_ >= recording_->header.instruments.size()) throw std::out_of_range("ReplayDevice: no such instrument");
}

ReadStatus ReplayDevice::read(double /*t_now_s*/, DeviceSample& sample) {
  const auto& stream = recording_->samples[instrument_];
  if (stream.empty()) return ReadStatus::end_of_stream;
  if (next_ >= stream.size()) {
    sample = stream.back().sample;
    return ReadStatus::end_of_stream;
  }
  const RecordedSample& recorded = stream[next_++];
  sample = recorded.sample;
  return recorded.status;
}

ForceCommand ReplayDevice::recorded_force() const {
  if (next_ == 0) return {};
  return recording_->forces[instrument_][next_ - 1];
}

}  // namespace lapknot::hw
