#pragma once
// Recordings: every device sample, every force sent back and every event of an attempt, at full
// rate, in a compact versioned binary file (layout in docs/recording.md).
//
// The file is a fixed preamble (magic, version), a header block, then a sequence of records. The
// header block and every record carry their own length and CRC-32, so a reader can tell the three
// ways a file ends: cleanly (an end record), cut short (a power cut: the last record is incomplete
// or the end record is missing; everything before it is good, `truncated` is set), or damaged (a
// CRC or a length that cannot be right: an InputError naming the byte offset). All integers and
// doubles are little-endian, written byte by byte, so files move between machines.
//
// Samples are stored as doubles exactly as the device returned them (with the read status), not as
// the guard corrected them: replaying them through the same guard and physics reproduces the run
// bit for bit.
#include <lapknot/hw/device.hpp>
#include <lapknot/hw/recording_key.hpp>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lapknot::hw {

inline constexpr char kRecordingMagic[8] = {'L', 'A', 'P', 'K', 'R', 'E', 'C', '\n'};
// Version 2 (issue 22.5) adds the signature record after the end record; version 1 files (no
// signature) are still read, as unsigned.
inline constexpr std::uint16_t kRecordingVersion = 2;
inline constexpr std::uint16_t kOldestRecordingVersion = 1;
// The largest recording read (docs/scenes.md, "Limits"): 2 GiB, about 2.8 hours at 1 kHz with
// two instruments (12 MB per minute); other input files are capped at kMaxInputFileBytes.
inline constexpr std::uintmax_t kMaxRecordingBytes = std::uintmax_t{2} << 30;

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), the zlib/PNG one. Continue a running CRC by
// passing the previous value.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t previous = 0);

struct RecordedInstrument {
  std::string name;      // "left", "right"
  std::string kind;      // InstrumentDevice::kind()
  DeviceLimits limits;   // the device's limits: a replay guards and clamps with the same numbers
};

struct RecordingHeader {
  std::uint64_t scene_hash = 0;
  std::string program_version;
  double tick_rate_hz = 1000.0;
  double start_time_unix_s = 0.0;             // wall clock at the first tick
  std::vector<RecordedInstrument> instruments;  // 1..255
};

enum class EventKind : std::uint8_t {
  grasp = 1,
  release = 2,
  puncture = 3,
  avulsion = 4,
  breakage = 5,
  fault = 6,   // code: SampleFault, or an engine watchdog code
  custom = 7,
};
std::string_view to_string(EventKind kind);

inline constexpr std::uint8_t kNoInstrument = 0xFF;
// The code of a custom event that carries a device's message (InstrumentDevice::take_message).
inline constexpr std::uint32_t kDeviceMessageEvent = 20;

struct RecordedEvent {
  std::uint64_t tick = 0;
  EventKind kind = EventKind::custom;
  std::uint8_t instrument = kNoInstrument;  // index into RecordingHeader::instruments
  std::uint32_t code = 0;                   // kind-specific (fault kind, node index, ...)
  std::string text;                         // short, at most kMaxEventText bytes (longer is cut)
};
inline constexpr std::size_t kMaxEventText = 255;

struct RecordedSample {
  DeviceSample sample;
  ReadStatus status = ReadStatus::ok;
};

struct Recording {
  RecordingHeader header;
  std::vector<std::uint64_t> ticks;                        // [tick record]
  std::vector<std::vector<RecordedSample>> samples;        // [instrument][tick record]
  std::vector<std::vector<ForceCommand>> forces;           // [instrument][tick record]
  std::vector<RecordedEvent> events;                       // in file order
  bool truncated = false;                                  // no end record: cut short
  std::uint64_t valid_bytes = 0;                           // bytes up to the last complete record
  std::uint16_t format_version = kRecordingVersion;
  // The signature record after the end record (version 2), if any: the key's id and the MAC over
  // the file's first signed_bytes bytes. check_recording_signature verifies it.
  bool is_signed = false;
  std::uint64_t signing_key_id = 0;
  std::uint64_t signed_bytes = 0;
};

// Reads a whole recording. Throws InputError(path, "byte N", ...) for a file that is not a
// recording, has an unsupported version, or is damaged at byte N.
Recording read_recording(const std::string& path);
// The same from bytes in memory; source names them in errors.
Recording parse_recording(std::span<const unsigned char> bytes, const std::string& source);

struct RecordingWriterConfig {
  std::size_t flush_every_records = 1000;  // about once a second at 1 kHz
  // Signs the recording (a signature record after the end record) with this key; nullptr: unsigned.
  // The key must outlive the writer's constructor only (the writer keeps its own HMAC state).
  const RecordingKey* signing_key = nullptr;
};

// write_tick/write_event only append to a buffer reserved for flush_every_records records (no
// allocation); every flush_every_records-th call writes to disk, which can stall. A real-time loop
// should therefore hand ticks to a recording thread, or record offline between ticks.
//
// A write that fails (a full disk, a file gone) throws InputError(path, "", "cannot write the
// recording: <why>") once, from the write_tick/write_event/flush/close that met it. The writer is
// then closed: failed() is true, failure() says why, and later writes and close() do nothing, so
// the file keeps what was written before the failure, readable as a truncated recording.
// (RealtimeLoop turns that throw into an event, a counter and zero force: docs/recording.md.)
class RecordingWriter {
 public:
  RecordingWriter(const std::string& path, const RecordingHeader& header, const RecordingWriterConfig& config = {});
  ~RecordingWriter();  // close()s, swallowing I/O errors
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // One entry per instrument in each span, in header order.
  void write_tick(std::uint64_t tick, std::span<const DeviceSample> samples, std::span<const ReadStatus> statuses,
                  std::span<const ForceCommand> forces);
  void write_event(const RecordedEvent& event);
  void flush();
  // Writes the end record and closes; later writes are bugs (after a failed write: ignored).
  void close();
  bool failed() const { return !failure_.empty(); }
  const std::string& failure() const { return failure_; }  // empty unless failed()

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::size_t instrument_count_ = 0;
  RecordingWriterConfig config_;
  std::vector<unsigned char> buffer_;
  std::size_t unflushed_records_ = 0;
  std::uint64_t tick_records_ = 0;
  std::string failure_;
  // With a signing key: the HMAC of every byte written, fed record by record as each is buffered
  // (about 4 us for a 203-byte tick record), not a whole flush at once, which took about 4 ms and
  // would stall a 1 kHz tick once a second.
  std::unique_ptr<RecordingSigner> signer_;
  std::size_t signed_bytes_ = 0;  // of buffer_, already fed to signer_
  void sign_buffered();
  [[noreturn]] void fail(int error);  // closes the file, keeps the reason, throws InputError
};

}  // namespace lapknot::hw
