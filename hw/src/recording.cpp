// Recording writer and reader (format in recording.hpp and docs/recording.md).
#include <lapknot/common/error.hpp>
#include <lapknot/common/input_file.hpp>
#include <lapknot/hw/guard.hpp>
#include <lapknot/hw/recording.hpp>

#include <sodium.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <type_traits>
#include <stdexcept>

namespace lapknot::hw {

namespace {

constexpr std::array<std::uint32_t, 256> make_crc32_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  return table;
}
constexpr auto kCrc32Table = make_crc32_table();

enum RecordType : std::uint8_t { kTickRecord = 1, kEventRecord = 2, kEndRecord = 3, kSignatureRecord = 4 };

constexpr std::size_t kPreambleBytes = 12;        // magic[8], u16 version, u16 flags
constexpr std::size_t kRecordFrameBytes = 9;      // u8 type, u32 length, ..., u32 crc
constexpr std::size_t kSampleBytes = 7 * 8 + 4 + 1 + 4 * 8;  // sample, status, force
constexpr std::size_t kEventFixedBytes = 8 + 1 + 1 + 4 + 1;
constexpr std::uint32_t kMaxHeaderBytes = 1u << 16;
// The signature record's payload: u8 algorithm (1: HMAC-SHA-256), u64 key id, the 32-byte MAC.
constexpr std::uint8_t kHmacSha256 = 1;
constexpr std::size_t kSignaturePayloadBytes = 1 + 8 + kRecordingMacBytes;
constexpr std::size_t kSignatureRecordBytes = kRecordFrameBytes + kSignaturePayloadBytes;

// --- little-endian encoding ---------------------------------------------------------------------

struct Encoder {
  std::vector<unsigned char>& out;
  void u8(std::uint8_t v) { out.push_back(v); }
  void u16(std::uint16_t v) { for (int i = 0; i < 2; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i))); }
  void u32(std::uint32_t v) { for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i))); }
  void u64(std::uint64_t v) { for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i))); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void bytes(std::string_view s) { out.insert(out.end(), s.begin(), s.end()); }
};

struct Decoder {
  const unsigned char* data;
  std::size_t pos;
  std::uint8_t u8() { return data[pos++]; }
  std::uint16_t u16() { std::uint16_t v = 0; for (int i = 0; i < 2; ++i) v |= std::uint16_t(data[pos++]) << (8 * i); return v; }
  std::uint32_t u32() { std::uint32_t v = 0; for (int i = 0; i < 4; ++i) v |= std::uint32_t(data[pos++]) << (8 * i); return v; }
  std::uint64_t u64() { std::uint64_t v = 0; for (int i = 0; i < 8; ++i) v |= std::uint64_t(data[pos++]) << (8 * i); return v; }
  double f64() { return std::bit_cast<double>(u64()); }
  std::string text(std::size_t n) { std::string s(reinterpret_cast<const char*>(data + pos), n); pos += n; return s; }
};

std::string hex(std::uint32_t v) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08x", v);
  return text;
}

// The DeviceLimits fields in file order (8 doubles per instrument in the header).
template <class Limits>  // DeviceLimits or const DeviceLimits
auto limit_fields(Limits& l) {
  using Field = std::conditional_t<std::is_const_v<Limits>, const double*, double*>;
  return std::array<Field, 8>{&l.max_force_per_axis_N, &l.max_force_norm_N,  &l.max_roll_torque_Nm,      &l.min_insertion_m,
          &l.max_insertion_m,      &l.max_angle_from_axis_rad, &l.max_tip_speed_m_per_s, &l.max_roll_speed_rad_per_s};
}
static_assert(sizeof(DeviceLimits) == 8 * sizeof(double), "a new DeviceLimits field needs a place in the header");

[[noreturn]] void damaged(const std::string& path, std::size_t offset, const std::string& message) {
  throw InputError(path, "byte " + std::to_string(offset), message);
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t previous) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint32_t c = previous ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = kCrc32Table[(c ^ bytes[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string_view to_string(EventKind kind) {
  switch (kind) {
    case EventKind::grasp: return "grasp";
    case EventKind::release: return "release";
    case EventKind::puncture: return "puncture";
    case EventKind::avulsion: return "avulsion";
    case EventKind::breakage: return "breakage";
    case EventKind::fault: return "fault";
    case EventKind::custom: return "custom";
  }
  return "unknown";
}

// --- writer -------------------------------------------------------------------------------------

RecordingWriter::RecordingWriter(const std::string& path, const RecordingHeader& header,
                                 const RecordingWriterConfig& config)
    : path_(path), instrument_count_(header.instruments.size()), config_(config) {
  if (config.signing_key) signer_ = std::make_unique<RecordingSigner>(*config.signing_key);
  if (header.instruments.empty() || header.instruments.size() > 254) {
    throw InputError(path, "instruments", "a recording needs 1 to 254 instruments");
  }
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw InputError(path, "", std::string("cannot create the recording: ") + std::strerror(errno));
  // Room for a whole flush interval of the largest records, so writing never grows the buffer.
  const std::size_t largest_record =
      kRecordFrameBytes + std::max(8 + instrument_count_ * kSampleBytes, kEventFixedBytes + kMaxEventText);
  buffer_.reserve(std::max<std::size_t>(1u << 12, std::min<std::size_t>(config_.flush_every_records, 1u << 16) * largest_record +
                                                      kMaxHeaderBytes));
  Encoder e{buffer_};
  for (char c : kRecordingMagic) e.u8(static_cast<std::uint8_t>(c));
  e.u16(kRecordingVersion);
  e.u16(0);  // flags, none defined
  std::vector<unsigned char> payload;
  Encoder h{payload};
  h.u64(header.scene_hash);
  h.f64(header.tick_rate_hz);
  h.f64(header.start_time_unix_s);
  const std::string version = header.program_version.substr(0, 0xFFFF);
  h.u16(static_cast<std::uint16_t>(version.size()));
  h.bytes(version);
  h.u8(static_cast<std::uint8_t>(header.instruments.size()));
  for (const auto& instrument : header.instruments) {
    for (const std::string& s : {instrument.name.substr(0, 255), instrument.kind.substr(0, 255)}) {
      h.u8(static_cast<std::uint8_t>(s.size()));
      h.bytes(s);
    }
    for (const double* field : limit_fields(instrument.limits)) h.f64(*field);
  }
  e.u32(static_cast<std::uint32_t>(payload.size()));
  buffer_.insert(buffer_.end(), payload.begin(), payload.end());
  e.u32(crc32(payload.data(), payload.size()));
  flush();  // a run that dies at once still leaves a readable, empty recording
}

RecordingWriter::~RecordingWriter() {
  try {
    close();
  } catch (const std::exception&) {
    // A destructor must not throw; the data written so far stays readable as a truncated file.
  }
}

namespace {
// Starts a record: type and a length placeholder patched by finish_record.
std::size_t begin_record(std::vector<unsigned char>& buffer, RecordType type) {
  const std::size_t start = buffer.size();
  Encoder{buffer}.u8(type);
  Encoder{buffer}.u32(0);
  return start;
}
void finish_record(std::vector<unsigned char>& buffer, std::size_t start) {
  const auto length = static_cast<std::uint32_t>(buffer.size() - start - 5);
  for (int i = 0; i < 4; ++i) buffer[start + 1 + i] = static_cast<unsigned char>(length >> (8 * i));
  Encoder{buffer}.u32(crc32(buffer.data() + start, buffer.size() - start));
}
}  // namespace

void RecordingWriter::write_tick(std::uint64_t tick, std::span<const DeviceSample> samples,
                                 std::span<const ReadStatus> statuses, std::span<const ForceCommand> forces) {
  if (failed()) return;  // reported once, when the write failed
  LAPKNOT_DEMAND(
      samples.size() == instrument_count_ && statuses.size() == instrument_count_ && forces.size() == instrument_count_,
      "RecordingWriter::write_tick: one sample, status and force per instrument");
  LAPKNOT_DEMAND(file_ != nullptr, "RecordingWriter::write_tick after close()");
  const std::size_t start = begin_record(buffer_, kTickRecord);
  Encoder e{buffer_};
  e.u64(tick);
  for (std::size_t i = 0; i < instrument_count_; ++i) {
    const DeviceSample& s = samples[i];
    e.f64(s.timestamp_s);
    for (int k = 0; k < 3; ++k) e.f64(s.direction_D[k]);
    e.f64(s.insertion_depth_m);
    e.f64(s.roll_rad);
    e.f64(s.jaw_opening);
    e.u32(s.buttons);
    e.u8(static_cast<std::uint8_t>(statuses[i]));
    for (int k = 0; k < 3; ++k) e.f64(forces[i].tip_force_D[k]);
    e.f64(forces[i].roll_torque_Nm);
  }
  finish_record(buffer_, start);
  sign_buffered();
  ++tick_records_;
  if (++unflushed_records_ >= config_.flush_every_records) flush();
}

void RecordingWriter::write_event(const RecordedEvent& event) {
  if (failed()) return;
  LAPKNOT_DEMAND(file_ != nullptr, "RecordingWriter::write_event after close()");
  const std::size_t start = begin_record(buffer_, kEventRecord);
  Encoder e{buffer_};
  e.u64(event.tick);
  e.u8(static_cast<std::uint8_t>(event.kind));
  e.u8(event.instrument);
  e.u32(event.code);
  const std::string_view text = std::string_view(event.text).substr(0, kMaxEventText);  // no copy
  e.u8(static_cast<std::uint8_t>(text.size()));
  e.bytes(text);
  finish_record(buffer_, start);
  sign_buffered();
  if (++unflushed_records_ >= config_.flush_every_records) flush();
}

void RecordingWriter::flush() {
  if (file_ == nullptr) return;
  sign_buffered();  // what reaches the file is what is signed
  if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size()) fail(errno);
  buffer_.clear();
  signed_bytes_ = 0;
  unflushed_records_ = 0;
  if (std::fflush(file_) != 0) fail(errno);
}

void RecordingWriter::sign_buffered() {
  if (!signer_ || signed_bytes_ == buffer_.size()) return;
  signer_->update(std::span<const unsigned char>(buffer_).subspan(signed_bytes_));
  signed_bytes_ = buffer_.size();
}

void RecordingWriter::fail(int error) {
  // The file keeps what reached it: complete records up to the failure (a record cut by it is
  // read as the end of a truncated recording). Nothing more is written, so the reason is reported
  // once, by this throw; later writes and close() do nothing.
  failure_ = "cannot write the recording: ";
  failure_ += std::strerror(error);
  std::fclose(file_);
  file_ = nullptr;
  buffer_.clear();
  signed_bytes_ = 0;
  unflushed_records_ = 0;
  throw InputError(path_, "", failure_);
}

void RecordingWriter::close() {
  if (file_ == nullptr) return;
  const std::size_t start = begin_record(buffer_, kEndRecord);
  Encoder{buffer_}.u64(tick_records_);
  finish_record(buffer_, start);
  flush();  // on a failure, fail() has closed the file
  if (signer_ && file_ != nullptr) {
    // The signature covers every byte before its record, the end record included; the record
    // itself is outside it (it is what the reader checks the rest against).
    const std::size_t signature = begin_record(buffer_, kSignatureRecord);
    Encoder e{buffer_};
    e.u8(kHmacSha256);
    e.u64(signer_->key_id());
    for (const unsigned char byte : signer_->finish()) e.u8(byte);
    finish_record(buffer_, signature);
    signer_.reset();
    if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size() || std::fflush(file_) != 0) fail(errno);
    buffer_.clear();
    signed_bytes_ = 0;
  }
  std::FILE* file = file_;
  file_ = nullptr;
  if (std::fclose(file) != 0) throw InputError(path_, "", std::string("cannot close the recording: ") + std::strerror(errno));
}

// --- reader -------------------------------------------------------------------------------------

Recording read_recording(const std::string& path) {
  // A directory, device or pipe is named as such (issue 28.9: a directory was an internal error).
  const std::string bytes = read_input_file(path, "recording", kMaxRecordingBytes);
  const std::span<const unsigned char> file(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
  return parse_recording(file, path);
}

namespace {

// Where the header's payload lies in the file (its CRC follows it).
struct HeaderBytes {
  std::size_t start = 0, end = 0;
};

// The magic, the format version, the flags, and the header's length and CRC.
HeaderBytes check_preamble(std::span<const unsigned char> file, const std::string& path, std::uint16_t& version) {
  const std::size_t size = file.size();
  if (size < sizeof kRecordingMagic || std::memcmp(file.data(), kRecordingMagic, sizeof kRecordingMagic) != 0) {
    const bool prefix = size < sizeof kRecordingMagic && std::memcmp(file.data(), kRecordingMagic, size) == 0;
    if (!prefix) damaged(path, 0, "not a lapknot recording (the file does not start with \"LAPKREC\")");
    damaged(path, size, "the file ends inside the preamble: nothing was recorded");
  }
  Decoder d{file.data(), sizeof kRecordingMagic};
  if (size < kPreambleBytes + 4) damaged(path, size, "the file ends inside the preamble: nothing was recorded");
  version = d.u16();
  if (version < kOldestRecordingVersion || version > kRecordingVersion) {
    damaged(path, 8, "recording format version " + std::to_string(version) + " is not supported; this build reads versions " +
                         std::to_string(kOldestRecordingVersion) + " to " + std::to_string(kRecordingVersion));
  }
  if (const std::uint16_t flags = d.u16(); flags != 0) damaged(path, 10, "unknown header flags " + std::to_string(flags));
  const std::uint32_t header_bytes = d.u32();
  if (header_bytes > kMaxHeaderBytes) damaged(path, 12, "header length " + std::to_string(header_bytes) + " is implausible");
  if (size < kPreambleBytes + 4 + header_bytes + 4) {
    damaged(path, 12, "the header (" + std::to_string(header_bytes) + " bytes from byte 16) runs past the end of the file (" +
                          std::to_string(size) + " bytes): nothing was recorded");
  }
  const std::size_t header_start = d.pos;
  const std::uint32_t header_crc = crc32(file.data() + header_start, header_bytes);
  Decoder crc_reader{file.data(), header_start + header_bytes};
  if (const std::uint32_t stored = crc_reader.u32(); stored != header_crc) {
    // Reported at the length field: a damaged length is as likely as a damaged payload.
    damaged(path, 12, "header CRC mismatch (stored " + hex(stored) + ", computed " + hex(header_crc) + ")");
  }
  return {header_start, header_start + header_bytes};
}

// The header's fields: the scene hash, the tick rate, the start, the program, the instruments.
void read_header(std::span<const unsigned char> file, const std::string& path, HeaderBytes bytes, RecordingHeader& header) {
  Decoder d{file.data(), bytes.start};
  // The CRC matched, so lengths inside the header are what the writer wrote; still bound-check
  // them, a CRC collision must not become an out-of-bounds read.
  const std::size_t header_end = bytes.end;
  auto need = [&](std::size_t n) {
    if (d.pos + n > header_end) damaged(path, d.pos, "header fields run past the header length");
  };
  need(8 + 8 + 8 + 2);
  header.scene_hash = d.u64();
  header.tick_rate_hz = d.f64();
  header.start_time_unix_s = d.f64();
  const std::uint16_t version_length = d.u16();
  need(version_length + 1u);
  header.program_version = d.text(version_length);
  const std::uint8_t instrument_count = d.u8();
  if (instrument_count == 0 || instrument_count == kNoInstrument) damaged(path, d.pos - 1, "instrument count must be 1..254");
  for (int i = 0; i < instrument_count; ++i) {
    RecordedInstrument instrument;
    for (std::string* s : {&instrument.name, &instrument.kind}) {
      need(1);
      const std::uint8_t n = d.u8();
      need(n);
      *s = d.text(n);
    }
    const std::size_t limits_offset = d.pos;
    for (double* field : limit_fields(instrument.limits)) {
      need(8);
      *field = d.f64();
    }
    // A replay clamps with these limits: no recording may switch the clamp off.
    try {
      validate_force_limits(instrument.limits, "instrument '" + instrument.name + "'");
    } catch (const InputError& e) {
      damaged(path, limits_offset, e.what());
    }
    header.instruments.push_back(instrument);
  }
}

// Whether a record frame's length fits its type (a type that is not one, or a signature record
// before the end record, is damage).
bool record_length_fits(std::uint8_t type, std::uint32_t length, std::size_t tick_payload, bool signature_here,
                        const std::string& path, std::size_t offset) {
  switch (type) {
    case kTickRecord: return length == tick_payload;
    case kEventRecord: return length >= kEventFixedBytes && length <= kEventFixedBytes + kMaxEventText;
    case kEndRecord: return length == 8;
    case kSignatureRecord:
      if (!signature_here) damaged(path, offset, "a signature record before the end record");
      return length == kSignaturePayloadBytes;
    default: damaged(path, offset, "unknown record type " + std::to_string(type));
  }
}

void read_tick_record(Decoder& r, std::size_t offset, const std::string& path, Recording& recording) {
  const std::uint64_t tick = r.u64();
  if (!recording.ticks.empty() && tick <= recording.ticks.back()) {
    damaged(path, offset, "tick " + std::to_string(tick) + " does not follow tick " + std::to_string(recording.ticks.back()));
  }
  recording.ticks.push_back(tick);
  for (std::size_t i = 0; i < recording.samples.size(); ++i) {
    RecordedSample recorded;
    DeviceSample& s = recorded.sample;
    s.timestamp_s = r.f64();
    for (int k = 0; k < 3; ++k) s.direction_D[k] = r.f64();
    s.insertion_depth_m = r.f64();
    s.roll_rad = r.f64();
    s.jaw_opening = r.f64();
    s.buttons = r.u32();
    const std::uint8_t status = r.u8();
    if (status > static_cast<std::uint8_t>(ReadStatus::fault)) damaged(path, r.pos - 1, "unknown read status " + std::to_string(status));
    recorded.status = static_cast<ReadStatus>(status);
    ForceCommand force;
    for (int k = 0; k < 3; ++k) force.tip_force_D[k] = r.f64();
    force.roll_torque_Nm = r.f64();
    recording.samples[i].push_back(recorded);
    recording.forces[i].push_back(force);
  }
}

void read_event_record(Decoder& r, std::uint32_t length, const std::string& path, Recording& recording) {
  const std::size_t instrument_count = recording.header.instruments.size();
  RecordedEvent event;
  event.tick = r.u64();
  const std::uint8_t kind = r.u8();
  if (kind < 1 || kind > static_cast<std::uint8_t>(EventKind::custom)) damaged(path, r.pos - 1, "unknown event kind " + std::to_string(kind));
  event.kind = static_cast<EventKind>(kind);
  event.instrument = r.u8();
  if (event.instrument != kNoInstrument && event.instrument >= instrument_count) {
    damaged(path, r.pos - 1, "event names instrument " + std::to_string(event.instrument) + " of " + std::to_string(instrument_count));
  }
  event.code = r.u32();
  const std::uint8_t text_length = r.u8();
  if (kEventFixedBytes + text_length != length) damaged(path, r.pos - 1, "event text length does not match the record length");
  event.text = r.text(text_length);
  recording.events.push_back(std::move(event));
}

void read_signature_record(Decoder& r, std::size_t offset, const std::string& path, Recording& recording) {
  if (const std::uint8_t algorithm = r.u8(); algorithm != kHmacSha256) {
    std::string what = "unknown signature algorithm ";
    what += std::to_string(algorithm);
    damaged(path, r.pos - 1, what);
  }
  recording.is_signed = true;
  recording.signing_key_id = r.u64();
  recording.signed_bytes = offset;
}

void read_end_record(Decoder& r, std::size_t offset, const std::string& path, const Recording& recording) {
  const std::uint64_t count = r.u64();
  if (count != recording.ticks.size()) {
    damaged(path, offset, "end record counts " + std::to_string(count) + " ticks, the file holds " + std::to_string(recording.ticks.size()));
  }
}

// The records from `offset` on: ticks and events, then the end record (and, from version 2, its
// signature). A file cut inside a record (a power cut) is a truncated recording, not damage.
void read_records(std::span<const unsigned char> file, const std::string& path, std::size_t offset, Recording& recording) {
  const std::size_t size = file.size();
  recording.valid_bytes = offset;
  const std::size_t tick_payload = 8 + recording.header.instruments.size() * kSampleBytes;
  bool ended = false;
  while (offset < size) {
    if (recording.is_signed) damaged(path, offset, "data after the signature record");
    // Version 2: the end record may be followed by one signature record, and nothing else.
    const bool signature_here = ended && recording.format_version >= 2 && file[offset] == kSignatureRecord;
    if (ended && !signature_here) damaged(path, offset, "data after the end record");
    if (size - offset < 5) break;  // cut inside a record frame
    Decoder r{file.data(), offset};
    const std::uint8_t type = r.u8();
    const std::uint32_t length = r.u32();
    if (!record_length_fits(type, length, tick_payload, signature_here, path, offset)) {
      damaged(path, offset + 1, "record length " + std::to_string(length) + " does not fit record type " + std::to_string(type));
    }
    if (size - offset < kRecordFrameBytes + length) break;  // cut inside the record: a power cut
    const std::uint32_t computed = crc32(file.data() + offset, 5 + length);
    Decoder crc_at{file.data(), offset + 5 + length};
    if (const std::uint32_t stored = crc_at.u32(); stored != computed) {
      damaged(path, offset, "record CRC mismatch (stored " + hex(stored) + ", computed " + hex(computed) + "); the file is damaged here");
    }
    if (type == kTickRecord) {
      read_tick_record(r, offset, path, recording);
    } else if (type == kEventRecord) {
      read_event_record(r, length, path, recording);
    } else if (type == kSignatureRecord) {
      read_signature_record(r, offset, path, recording);
    } else {
      read_end_record(r, offset, path, recording);
      ended = true;
    }
    offset += kRecordFrameBytes + length;
    if (type != kSignatureRecord) recording.valid_bytes = offset;
  }
  recording.truncated = !ended;
}

}  // namespace

Recording parse_recording(std::span<const unsigned char> file, const std::string& path) {
  Recording recording;
  const HeaderBytes header = check_preamble(file, path, recording.format_version);
  read_header(file, path, header, recording.header);
  recording.samples.resize(recording.header.instruments.size());
  recording.forces.resize(recording.header.instruments.size());
  read_records(file, path, header.end + 4, recording);
  return recording;
}

// --- signatures ---------------------------------------------------------------------------------

namespace {
// The signature record at the end of `file`, when the file ends with one whose frame and CRC are
// sound: its key id and MAC. The records before it are not parsed (read_recording does that).
struct Trailer {
  std::uint64_t key_id = 0;
  std::array<unsigned char, kRecordingMacBytes> mac{};
};
std::optional<Trailer> signature_trailer(std::span<const unsigned char> file) {
  // Only the record itself is looked at: the MAC covers everything before it (magic and version
  // too), and parse_recording checks that a version-2 file has it in its place.
  if (file.size() < kPreambleBytes + kSignatureRecordBytes) return std::nullopt;
  const std::size_t start = file.size() - kSignatureRecordBytes;
  Decoder d{file.data(), start};
  if (d.u8() != kSignatureRecord || d.u32() != kSignaturePayloadBytes || d.u8() != kHmacSha256) return std::nullopt;
  Trailer trailer;
  trailer.key_id = d.u64();
  for (auto& byte : trailer.mac) byte = d.u8();
  if (d.u32() != crc32(file.data() + start, kSignatureRecordBytes - 4)) return std::nullopt;
  return trailer;
}
}  // namespace

bool has_signature_record(std::span<const unsigned char> file) { return signature_trailer(file).has_value(); }

SignatureCheck check_recording_signature(std::span<const unsigned char> file, const RecordingKey& key, const std::string& source) {
  const auto trailer = signature_trailer(file);
  if (!trailer) {
    // No sound signature record at the end: unsigned if the file reads as a recording without one
    // (parse_recording throws for a damaged one, a damaged signature record included).
    return parse_recording(file, source).is_signed ? SignatureCheck::kChanged : SignatureCheck::kUnsigned;
  }
  if (trailer->key_id != key.id()) return SignatureCheck::kOtherKey;
  RecordingSigner signer(key);
  signer.update(file.first(file.size() - kSignatureRecordBytes));
  const auto mac = signer.finish();
  // Constant time: a forger learns nothing from how long a wrong MAC takes to refuse.
  return sodium_memcmp(mac.data(), trailer->mac.data(), mac.size()) == 0 ? SignatureCheck::kValid : SignatureCheck::kChanged;
}

std::string signature_problem(SignatureCheck check, const RecordingKey& key, std::span<const unsigned char> file) {
  char ids[96];
  const auto trailer = signature_trailer(file);
  std::snprintf(ids, sizeof ids, "signed with key %016llx; this installation's key %s is %016llx",
                static_cast<unsigned long long>(trailer ? trailer->key_id : 0), key.path.c_str(),
                static_cast<unsigned long long>(key.id()));
  switch (check) {
    case SignatureCheck::kValid: return "";
    case SignatureCheck::kUnsigned:
      return "is missing: the recording is unsigned (written before lapknot signed recordings, format version 1, or "
             "without a key), so where it came from cannot be checked";
    case SignatureCheck::kOtherKey:
      return "does not verify: the recording was signed with another installation's key (" + std::string(ids) +
             "), or changed after it was written";
    case SignatureCheck::kChanged:
      return "does not verify: the recording was changed after it was written (or signed with another installation's "
             "key); use the recording as lapknot wrote it";
  }
  return "";
}

}  // namespace lapknot::hw
