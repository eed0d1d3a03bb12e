// `rtwin teleop serve` and the reference master as library calls
// (docs/teleop_serve.md): the twin as a real-time slave over UDP. The
// palpation scene with PERR, KFF, P+FF or the probe, its servo and gel, paced
// to the wall clock at the model's rate (1 kHz, clock_nanosleep on
// CLOCK_MONOTONIC); master poses come in over UDP at the master's own rate
// (rtwin's JSON or the dVRK socket streamer's), the force to display goes
// back every period. A master silent for hold_timeout_s puts the slave in a
// hold (its last position, zero force to the master) until a fresh stream.
// The link is measured: packets, rate, round trip, jitter, lost, late,
// out-of-order and bad packets, overrun periods, the longest gap.
//
// The reference master (RunReferenceMaster) plays the palpation study's
// simulated operator and Phantom (teleop::RemoteMaster) over the link, or
// replays a recorded master trajectory (a trial.csv).
//
// Options are typed and checked before any work (rtw::OptionError naming the
// field); nothing here writes a file (the callers do, with rtw::OutputFolder).
#ifndef RTW_EXPERIMENTS_TELEOP_SERVE_H_
#define RTW_EXPERIMENTS_TELEOP_SERVE_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/src/base/udp.h"
#include "rtwin/teleop/remote.h"

namespace rtw::experiments {

// Longest session (s): the trial's samples are kept in memory (about 170
// bytes per period: 200 MB at 1200 s).
inline constexpr double kMaxServeSeconds = 1200.0;

// The served scene.
enum class ServeScene {
  kPalpation,    // scene_palpation_<sample>.xml: the probe arm over the gel (thesis 4.6)
  kTrainingBox,  // scene.xml: the training box, both arms with their tools
};
// "palpation" | "box"; else OptionError(field).
ServeScene ParseServeScene(const std::string& word, const char* field);

struct ServeOptions {
  // Controller, gains, sample, seed (the sensor model's), operator settings
  // for the analysis, scale. common.duration: the session's length, in
  // [1, kMaxServeSeconds] s; the channel's simulated delay, jitter and loss
  // must be 0 (the network is the channel).
  TeleopRunOptions run;
  ServeScene scene = ServeScene::kPalpation;
  // The training box's served arms, each once: "left", "right" (the
  // palpation scene has one arm, its own). A master names its arm in its
  // messages (rtwin's "arm", the dVRK's MovingFrame MTML / MTMR) unless the
  // session serves one.
  std::vector<std::string> arms = {"left", "right"};
  std::string listen = "127.0.0.1:47000";  // HOST:PORT (port 0: any free one)
  std::string reply;                       // HOST:PORT; empty: the master's own address
  double hold_timeout_s = 0.020;           // [0.002, 1] s without a packet: hold
  int resume_packets = 5;                  // [1, 1000] packets of a fresh stream to resume
  double wait_s = 60.0;                    // [0, 3600] s to wait for the first packet
  // R_WM: the master frame's rotation in the world (w, x, y, z), unit.
  std::array<double, 4> master_rotation_wxyz = {1.0, 0.0, 0.0, 0.0};
  teleop::PacketLimits limits;
  // Packets read per period at most (the rest wait in the socket's queue):
  // a flood cannot stall the loop. [1, 4096].
  int max_packets_per_period = 64;
  // SCHED_FIFO priority of the loop's thread, [1, 99]; 0: the normal
  // scheduler. Refused (no CAP_SYS_NICE): a warning, the session goes on.
  int realtime_priority = 0;
};

// A bound, checked session: the socket is open before any work.
struct ServeSession {
  ServeOptions options;
  TeleopRun run;  // palpation scene, gains, trial options (the timeline for the analysis)
  // The training box, when served: its model, path and arms.
  std::string box_path;
  twin::ModelPtr box;
  std::vector<std::string> arm_names;  // the served arms, in the loop's order
  std::unique_ptr<UdpSocket> socket;
  UdpAddress listen, reply;
  bool fixed_reply = false;
  // Warnings for the user (a listen address beyond the loopback).
  std::vector<std::string> warnings;
};

// Checks the options (field names as ServeOptions'), loads the scene and
// binds the socket (std::runtime_error when the address is taken).
ServeSession PrepareServe(const ServeOptions& o);

// One hold of the slave.
struct HoldEvent {
  double t_start = 0;        // s, session time
  double t_end = -1;         // s, when the fresh stream resumed it; -1: never
  double silent_ms = 0;      // ms from the last packet's arrival to the hold
};

// The link's figures (docs/teleop_serve.md, "The loop, measured").
struct LinkStats {
  std::int64_t datagrams = 0;  // every datagram read
  std::int64_t accepted = 0;   // valid, in order, from the stream's master
  std::int64_t used = 0;       // periods that used a packet newer than the last
  std::int64_t bad[teleop::kPacketErrorCount] = {};  // dropped, by PacketError
  std::int64_t foreign = 0;       // from another address while a stream was live
  std::int64_t duplicate = 0, out_of_order = 0;
  std::int64_t lost = 0;          // sequence numbers never received (rtwin format)
  std::int64_t late = 0;          // one-way delay beyond the fastest packet's by > 1 period
  std::int64_t replies = 0, replies_failed = 0;
  std::int64_t periods = 0, overruns = 0;  // periods that ended after their deadline
  double max_overrun_ms = 0;
  double wall_s = 0;                 // from the first packet to the end
  // Per period: the work from wake-up to the end of the step (ms).
  std::vector<float> interarrival_ms, transit_variation_ms, rtt_ms, work_ms;
  std::uint64_t first_seq = 0, last_seq = 0;
  bool have_seq = false;
  teleop::MasterFormat format = teleop::MasterFormat::kRtwin;
  std::string master_address;
};

// One served arm's session.
struct ServedArmResult {
  std::string name;  // "right" on the palpation scene
  LinkStats link;
  std::vector<HoldEvent> holds;
  std::vector<TrialSample> samples;  // the training box's (the palpation's are trial.samples)
  int unreachable_periods = 0;
  // The training box: the jaw opening at the end and its largest (m, the
  // two jaws' joint positions summed; the MJCF range's twice).
  double final_grip = 0, max_grip = 0;
};

struct ServeResult {
  PalpationTrialResult trial;  // palpation: samples, metrics (the master's phases)
  std::vector<ServedArmResult> arms;
  // Datagrams of a two-arm session that name no served arm or do not parse.
  LinkStats unrouted;
  // "duration" (ran its length), "signal" (*stop was set), "no_master" (no
  // packet within wait_s), "unstable" or "fault" (the trial's stop rule, a
  // MuJoCo warning).
  std::string ended_by;
  std::string scheduler;  // "SCHED_FIFO <priority>", "normal", or why not
};

// Runs the session: waits for the first packet (up to wait_s), then paces
// the loop until common.duration, *stop (a signal handler's flag) or a stop
// of the trial. `progress` (when given) is called about once per second.
// The trial.csv files of a session: {"trial.csv"} on the palpation scene,
// {"trial_left.csv", "trial_right.csv"} (the served ones) on the box, each
// with the columns of `teleop run`'s.
void WriteServeTrials(const ServeSession& s, const ServeResult& r,
                      const std::function<std::string(const std::string& name)>& file);

ServeResult RunServe(ServeSession& session, const volatile int* stop,
                     const std::function<void(double t, const LinkStats&)>& progress = nullptr);

// report.json of `rtwin teleop serve`: on the palpation scene the metrics as
// `teleop run`'s, the link, the holds; on the training box each arm's tip
// tracking, tool force, link and holds; the options.
nlohmann::json ServeReport(const ServeSession& s, const ServeResult& r);
// The link block alone (counts, rates, percentiles in ms).
nlohmann::json LinkStatsJson(const LinkStats& l);

// ---- the reference master ----------------------------------------------
struct ReferenceMasterOptions {
  // Controller (the device: kProbe holds a probe, the others a Phantom),
  // sample (the scene's geometry for the operator's plan), seed (the
  // operator's), duration, operator settings, scale: as `teleop run`.
  TeleopRunOptions run;
  std::string server = "127.0.0.1:47000";  // HOST:PORT of `teleop serve`
  double rate_hz = 1000.0;                 // [10, 10000] packets per second
  // A recorded master trajectory (trial.csv of teleop run or serve: t,
  // phase, master_x/y/z (m, world), hand_fx/y/z (N)) replayed instead of the
  // simulated operator; empty: the operator.
  std::string replay_csv;
  // Stop sending at this time (s; the tests' silent master), then go on
  // listening until the duration ends. Negative: never; at most 1200 s.
  double stop_sending_at = -1.0;
  int realtime_priority = 0;  // as ServeOptions::realtime_priority
  // After sending, wait up to this long (s, [0, 0.9 / rate_hz]) for the
  // answer to that packet before the device steps, so that on a fast link
  // the device displays the force of its own position (the in-process
  // loop); then, or at once with 0, the newest reply's force.
  double answer_wait_s = 0.0005;
  // The arm its messages name ("left", "right"; empty: none, for a session
  // of one arm).
  std::string arm;
  // When given, counts the packets sent as they go (a caller's progress).
  std::atomic<std::int64_t>* sent_counter = nullptr;
};

struct ReferenceMasterResult {
  std::int64_t sent = 0, send_failed = 0, replies = 0, bad_replies = 0;
  std::int64_t hold_replies = 0;  // replies that said the slave holds
  std::int64_t answered_in_period = 0;  // packets whose answer came within answer_wait_s
  std::int64_t periods = 0, overruns = 0;
  std::vector<float> rtt_ms;  // from the echoed send time (the master's clock)
  double wall_s = 0;
  std::string scheduler;
};

ReferenceMasterResult RunReferenceMaster(const ReferenceMasterOptions& o, const volatile int* stop = nullptr);
nlohmann::json ReferenceMasterJson(const ReferenceMasterOptions& o, const ReferenceMasterResult& r);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_TELEOP_SERVE_H_
