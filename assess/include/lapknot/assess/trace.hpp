#pragma once
// An attempt as the assessment sees it: plain arrays filled from a recording, nothing else.
//
// The assessment never reads devices, scenes or the physics state directly; the lead's
// recording-to-trace conversion fills this struct once, and every metric is a pure function of
// it. That is what makes re-scoring an old attempt under a new rubric possible without the trainee.
// All quantities are SI (s, m, rad, N); metrics convert lengths to mm for people.
// Struct-of-arrays: within one track every array has the same length (n samples), checked by
// validate_trace(). Knot results are plain values (common/knot_type.hpp) so this header needs no knot code.
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lapknot/common/knot_type.hpp"

namespace lapknot::assess {

using Vec3 = std::array<double, 3>;

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

// One sample of an instrument, for filling a track one step at a time.
struct InstrumentSample {
  double time = 0.0;
  Vec3 tip_position{0.0, 0.0, 0.0};
  Vec3 trocar_direction{0.0, 0.0, 1.0};
  double insertion_depth = 0.0;
  double roll = 0.0;
  double jaw_opening = 0.0;
  Vec3 thread_force{0.0, 0.0, 0.0};
  bool grasping = false;
  double object_distance = kNotMeasured;
};

// One instrument (left or right) sampled at the device rate.
struct InstrumentTrack {
  std::vector<double> time;              // [n] s, strictly increasing
  std::vector<Vec3> tip_position;        // [n] m, world frame
  std::vector<Vec3> trocar_direction;    // [n] unit vector through the trocar pivot
  std::vector<double> insertion_depth;   // [n] m along the trocar direction
  std::vector<double> roll;              // [n] rad, unwrapped or wrapped (differences are unwrapped)
  std::vector<double> jaw_opening;       // [n] 0 closed .. 1 open
  std::vector<Vec3> thread_force;        // [n] N, force on the thread at this grasp (0 if none)
  std::vector<std::uint8_t> grasping;    // [n] 1 while the jaws hold the thread or needle
  // [n] or empty: m from the jaws (hinge to a jaw length along the shaft) to the nearest point of
  // the thread or the needle. NaN or empty: not recorded (traces made before issue 22), and missed
  // grasps are then not measured.
  std::vector<double> object_distance;

  std::size_t size() const { return time.size(); }
  void push_back(const InstrumentSample& sample);  // appends to every array, keeping them equal
};

// Force applied to the tissue (the slit pad), sampled at the physics rate.
struct TissueTrack {
  std::vector<double> time;   // [m] s
  std::vector<Vec3> force;    // [m] N, total force on the tissue
  std::size_t size() const { return time.size(); }
};

enum class EventKind { grasp, release, puncture, avulsion, thread_breakage, fault, knot_complete };

// What a grasp or release took or let go (none for other kinds, and for traces that do not say).
enum class GraspedObject { none, thread, needle };

// Discrete things that happened, in time order.
struct Event {
  double time = 0.0;                 // s
  EventKind kind = EventKind::grasp;
  int instrument = -1;               // 0 left, 1 right, -1 none
  Vec3 position{0.0, 0.0, 0.0};      // m, where it happened (puncture point, grasp point)
  std::string detail;                // free text, e.g. the fault reason
  GraspedObject object = GraspedObject::none;  // grasp/release: the thread or the needle
  bool premade = false;              // puncture: of the scene's own stitch, there before the attempt
};

// The surface gap between the two instruments' bodies (shafts from the trocar and both jaws, as
// the scene defines them), sampled at the device rate; empty when the scene has no instrument
// bodies or the trace was made before it was recorded (issue 22).
struct InstrumentGapTrack {
  std::vector<double> time;  // [g] s
  std::vector<double> gap;   // [g] m, negative where the bodies overlap
  std::size_t size() const { return time.size(); }
};

// How the needle met the tissue at a puncture the attempt made (not the scene's pre-made stitch).
struct PunctureGeometry {
  double time = 0.0;                   // s
  bool entry = true;                   // entry (into the face) or exit (out of it)
  Vec3 normal{0.0, 0.0, 1.0};          // unit outward normal of the face punctured
  Vec3 needle_direction{0.0, 0.0, 1.0};  // unit tangent of the needle's arc where it crosses the face
};

// One throw of the tied knot, as plain data (the knot-topology layer's view, copied).
struct ThrowRecord {
  int wraps = 1;      // 1 single, 2 double (surgeon's) throw
  ThrowSense sense = ThrowSense::kRight;  // opposite senses between throws give square type
};

struct AttemptTrace {
  std::array<InstrumentTrack, 2> instruments;  // [0] left, [1] right
  TissueTrack tissue;
  std::vector<Event> events;                   // sorted by time

  std::vector<Vec3> puncture_positions;        // [p] m, where the needle entered/exited the tissue in
                                               // the attempt (not the scene's pre-made stitch)
  std::vector<Vec3> target_marks;              // [q] m, the marks the trainee aimed for
  std::vector<PunctureGeometry> puncture_geometry;  // the attempt's punctures with the needle's
                                               // direction (empty: not recorded, or none made)
  InstrumentGapTrack instrument_gap;

  double slit_gap = kNotMeasured;              // m, gap left in the slit after tying
  double thread_breaking_load = kNotMeasured;  // N, from the suture material (knot-pull strength)

  // Final knot, filled from the knot-topology layer; kUnknot when no knot was tied.
  KnotType knot_type = KnotType::kUnknot;
  std::vector<ThrowRecord> throws;             // in the order they were tied
  bool knot_untied_under_load = false;         // the security re-simulation pulled it apart
  double knot_slip = kNotMeasured;             // m, slip under the security pull, if computed
};

// Problems with the shapes of a trace (mismatched array lengths, time not increasing); empty if fine.
std::vector<std::string> validate_trace(const AttemptTrace& trace);

const char* to_string(EventKind kind);

}  // namespace lapknot::assess
