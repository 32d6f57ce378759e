#pragma once
// A recorded instrument, served sample for sample: the n-th read() returns the n-th recorded
// sample with its recorded status, whatever t_now is, so a replay runs as fast as the loop allows
// and reproduces the recorded run tick for tick. Past the last sample it holds that sample and
// returns end_of_stream.
#include <lapknot/hw/device.hpp>
#include <lapknot/hw/recording.hpp>

#include <memory>
#include <string>

namespace lapknot::hw {

class ReplayDevice final : public InstrumentDevice {
 public:
  // stream: an instrument name from the recording's header or its index ("0"); empty picks the
  // only instrument of a one-instrument recording. field names the option for errors.
  ReplayDevice(const std::string& path, const std::string& stream, const std::string& field = "device");
  ReplayDevice(std::shared_ptr<const Recording> recording, std::size_t instrument);

  void open() override { next_ = 0; }
  ReadStatus read(double t_now_s, DeviceSample& sample) override;
  void write(const ForceCommand& command) override { last_command_ = command; }
  std::string_view kind() const override { return "replay"; }
  // The recorded device's limits, so the guard and force shaping behave as in the recorded run.
  const DeviceLimits& limits() const override { return recording_->header.instruments[instrument_].limits; }
  void close() override {}

  const Recording& recording() const { return *recording_; }
  std::size_t instrument() const { return instrument_; }
  // Index of the sample the next read() returns.
  std::size_t position() const { return next_; }
  // The force recorded for the sample last returned (zero before the first read).
  ForceCommand recorded_force() const;
  const ForceCommand& last_command() const { return last_command_; }

 private:
  std::shared_ptr<const Recording> recording_;
  std::size_t instrument_ = 0;
  std::size_t next_ = 0;
  ForceCommand last_command_;
};

}  // namespace lapknot::hw
