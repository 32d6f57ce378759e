#!/bin/sh
# Issue 26.1: how a session with a person ends, one case per ctest entry.
#   sh session_endings.sh LAPKNOT DATA_DIR WORK_DIR CASE
# Each way a session ends (--duration, the streams' end, SIGINT, SIGTERM) leaves a closed
# recording that `lapknot replay` reproduces bit for bit; `train` stores a session a signal ended
# as an incomplete attempt, or nothing with --discard-on-interrupt; a live device without
# --realtime is refused; progress lines go to stderr, one a step when it is not a terminal.
set -u
lapknot=$1 data=$2 work=$3 case=$4
dir="$work/endings-$case"
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir" || exit 1

fail() { echo "FAIL ($case): $*"; for f in *.txt; do [ -f "$f" ] && sed "s/^/  $f: /" "$f"; done; exit 1; }
scene="$data/scenes/thread-handling.json"
devices="--left scripted:$data/trajectories/thread-handling-expert-left.json --right scripted:$data/trajectories/thread-handling-expert-right.json"
# replays RECORDING: exit 0 and the final state matches bit for bit.
replays() {
  "$lapknot" replay "$1" > replay.txt 2>&1 || fail "replay of $1 exited $?"
  grep -q 'replay matches the recorded final state bit for bit' replay.txt || fail "replay of $1 does not match"
}
new_trainee() { "$lapknot" trainee add --name T --cohort c --db t.db > /dev/null || fail "trainee add"; }
# interrupt SIGNAL COMMAND...: runs the command in the background, sends SIGNAL after 1.5 s of
# its (paced) session, waits for it; its exit status in $code. A non-interactive shell starts a
# background job with SIGINT ignored (and lapknot leaves an ignored SIGINT ignored), so env puts
# the default back first, as for a job started from a terminal.
interrupt() {
  signal=$1; shift
  env --default-signal=INT "$@" > out.txt 2> err.txt &
  pid=$!
  sleep 1.5
  kill -s "$signal" "$pid" || fail "cannot signal $pid"
  wait "$pid"
  code=$?
}
attempts() { sqlite3 t.db "SELECT count(*) FROM attempts"; }

case $case in
  run_duration)
    # --duration ends the session after exactly its ticks; the replay runs those and no more.
    "$lapknot" run "$scene" $devices --duration 0.5 --record a.lkrec > out.txt 2>&1 || fail "run exited $?"
    grep -q ': 500 ticks (.*stopped: duration' out.txt || fail "not 500 ticks stopped by duration"
    replays a.lkrec
    grep -q ': 500 ticks (' replay.txt || fail "the replay ran another number of ticks"
    ;;
  run_stream_end)
    # The scripted streams end: the session ends with them (its goal met), and replays.
    "$lapknot" run "$scene" $devices --record a.lkrec > out.txt 2>&1 || fail "run exited $?"
    grep -q 'stopped: devices ended' out.txt || fail "not stopped by the streams' end"
    replays a.lkrec
    ;;
  run_goal_met)
    # Issue 26.1: the needle hand-off ends 0.5 s after its second hand-off (goal met), is scored,
    # and replays bit for bit saying how it ended; without --end-on-goal a scripted run goes on to
    # its script's end; --end-on-goal needs an exercise and takes yes or no.
    handoff="--left scripted:$data/trajectories/needle-handoff-expert-left.json --right scripted:$data/trajectories/needle-handoff-expert-right.json"
    "$lapknot" run --exercise needle-handoff $handoff --end-on-goal yes --record a.lkrec > out.txt 2>&1 || fail "run exited $?"
    grep -q ': 4193 ticks (.*stopped: goal met' out.txt || fail "not ended by its goal at 4.193 s"
    grep -q 'session ended: goal met: needle handed over 2 times, held by the right alone for 0.5 s (met at 4.193 s)' out.txt ||
      fail "no goal line"
    grep -q 'score .* PASSED' out.txt || fail "not scored as passed"
    replays a.lkrec
    grep -q 'session ended: goal met' replay.txt || fail "the replay does not know how it ended"
    "$lapknot" run --exercise needle-handoff $handoff > plain.txt 2>&1 || fail "run without a goal exited $?"
    grep -q 'stopped: devices ended' plain.txt || fail "a scripted run without --end-on-goal ended otherwise"
    "$lapknot" run "$scene" $devices --end-on-goal yes 2> err.txt; test $? -eq 2 || fail "--end-on-goal without --exercise accepted"
    grep -qF -- '--end-on-goal: needs --exercise ID' err.txt || fail "--end-on-goal without --exercise: no reason"
    "$lapknot" run --exercise needle-handoff $handoff --end-on-goal maybe 2> err.txt; test $? -eq 2 || fail "--end-on-goal maybe accepted"
    grep -qF -- "--end-on-goal: must be yes or no, got 'maybe'" err.txt || fail "--end-on-goal maybe: no reason"
    ;;
  train_goal_met)
    # train --end-on-goal yes: the attempt ends with its goal, is stored complete and passed.
    # A curriculum of the hand-off alone (in the bundled one it opens after thread handling).
    cat > handoff.json <<EOF
{"schema_version": 1, "id": "handoff-only", "title": "Hand-off", "modules": [{"id": "m", "title": "M", "exercises": [
 {"id": "needle-handoff", "title": "Needle hand-off", "scene": "$data/scenes/needle-handoff.json",
  "instruments": {"left": "grasper", "right": "needle_driver"}, "task": {"start": "first_grasp", "end": "last_event"},
  "rubric": {"version": 1, "cutoff_s": 300, "criteria": [{"metric": "needle.transfers", "op": ">=", "threshold": 2},
   {"metric": "right.holds_needle_at_end", "op": "==", "threshold": 1}]},
  "proficiency": {"consecutive": 2, "additional": 3}, "practice_cap": 30}]}]}
EOF
    new_trainee
    "$lapknot" train --trainee 1 --curriculum handoff.json --end-on-goal yes --db t.db \
      --left scripted:$data/trajectories/needle-handoff-expert-left.json --right scripted:$data/trajectories/needle-handoff-expert-right.json \
      > out.txt 2> err.txt || fail "train exited $?"
    grep -q 'PASSED' out.txt || fail "not passed"
    grep -q 'session ended: goal met' out.txt || fail "not ended by its goal"
    replays t.db.recordings/*.lkrec
    ;;
  run_sigint | run_sigterm)
    signal=INT
    [ "$case" = run_sigterm ] && signal=TERM
    interrupt $signal "$lapknot" run "$scene" $devices --realtime --duration 30 --record a.lkrec
    [ "$code" -eq 0 ] || fail "run exited $code after SIG$signal"
    grep -q "stopped: SIG$signal" out.txt || fail "the run did not stop on SIG$signal"
    grep -q "the session was ended by the trainee (SIG$signal) at [0-9.]* s" out.txt || fail "no reason printed"
    ticks=$(sed -n 's/.*: \([0-9]*\) ticks (.*/\1/p' out.txt)
    [ "$ticks" -gt 500 ] && [ "$ticks" -lt 20000 ] || fail "ran $ticks ticks, not about 1.5 s of them"
    replays a.lkrec
    grep -q "the session was ended by the trainee (SIG$signal)" replay.txt || fail "the replay does not know how it ended"
    ;;
  train_duration)
    # train --duration 0.5 stores an attempt of 0.5 s, which replays bit for bit.
    new_trainee
    "$lapknot" train --trainee 1 $devices --duration 0.5 --db t.db > out.txt 2> err.txt || fail "train exited $?"
    seconds=$(sqlite3 t.db "SELECT round((julianday(ended_at) - julianday(started_at)) * 86400, 3) FROM attempts")
    [ "$seconds" = "0.5" ] || fail "the attempt lasted $seconds s, not 0.5"
    replays t.db.recordings/*.lkrec
    "$lapknot" assess t.db.recordings/*.lkrec --exercise thread-handling --db t.db > assess.json 2>&1 || fail "assess exited $?"
    grep -q '"replay_matches_recording": true' assess.json || fail "assess: the replay does not match"
    "$lapknot" train --trainee 1 $devices --duration 0 --db t.db 2> err.txt; test $? -eq 2 || fail "--duration 0 accepted"
    grep -qF -- '--duration: must be in (0, 7200] s' err.txt || fail "--duration 0: no range named"
    ;;
  train_sigint)
    # Ctrl-C: the attempt is stored as incomplete (not passed, score 0, the reason), its recording
    # closed and replayable; no orphan recording.
    new_trainee
    interrupt INT "$lapknot" train --trainee 1 $devices --realtime --db t.db
    [ "$code" -eq 0 ] || fail "train exited $code after SIGINT"
    grep -q 'ended by the trainee (SIGINT) at [0-9.]* s: the attempt is incomplete' out.txt || fail "no incomplete reason"
    grep -q 'score 0.0 / 100, not passed' out.txt || fail "an interrupted attempt was scored"
    [ "$(attempts)" = 1 ] || fail "$(attempts) attempts stored, not 1"
    [ "$(sqlite3 t.db 'SELECT passed FROM attempts')" = 0 ] || fail "stored as passed"
    sqlite3 t.db "SELECT score_breakdown_json FROM attempts" | grep -q 'ended by the trainee (SIGINT)' || fail "reason not stored"
    "$lapknot" db orphans --db t.db > orphans.txt 2>&1
    grep -q 'orphan recordings in t.db.recordings: 0' orphans.txt || fail "an orphan recording is left"
    replays t.db.recordings/*.lkrec
    "$lapknot" assess t.db.recordings/*.lkrec --exercise thread-handling --db t.db > assess.json 2>&1
    grep -q '^    "passed": false' assess.json || fail "assess passed an interrupted attempt"
    ;;
  train_sigint_discard)
    new_trainee
    interrupt INT "$lapknot" train --trainee 1 $devices --realtime --discard-on-interrupt --db t.db
    [ "$code" -eq 0 ] || fail "train exited $code after SIGINT"
    grep -q 'attempt not stored: the session was ended by the trainee (SIGINT)' out.txt || fail "no discard message"
    [ "$(attempts)" = 0 ] || fail "$(attempts) attempts stored, not 0"
    [ -z "$(ls t.db.recordings)" ] || fail "recordings left: $(ls t.db.recordings)"
    ;;
  live_device_unpaced)
    # Refused before any connection is tried (exit 2), naming the option and the fix.
    "$lapknot" run "$scene" --right igtl:127.0.0.1:9 2> err1.txt; test $? -eq 2 || fail "run: unpaced igtl accepted"
    grep -qF -- "--right: 'igtl:127.0.0.1:9' is a live device: add --realtime" err1.txt || fail "run: no reason"
    new_trainee
    "$lapknot" train --trainee 1 --left xitact:0 --db t.db 2> err2.txt; test $? -eq 2 || fail "train: unpaced xitact accepted"
    grep -qF -- "--left: 'xitact:0' is a live device: add --realtime" err2.txt || fail "train: no reason"
    ;;
  progress)
    # Not a terminal: a line each second of the session on stderr; --quiet: none; stdout unchanged.
    new_trainee
    "$lapknot" train --trainee 1 $devices --duration 2.5 --db t.db > out.txt 2> err.txt || fail "train exited $?"
    [ "$(grep -c '^train: T: [0-9]* s of 2.5 s$' err.txt)" -eq 2 ] || fail "not two progress lines"
    grep -q '^attempt 1: ' out.txt || fail "no result on stdout"
    "$lapknot" train --trainee 1 $devices --duration 2.5 --quiet --db t.db > out2.txt 2> err2.txt || fail "train --quiet exited $?"
    [ ! -s err2.txt ] || fail "--quiet wrote to stderr"
    "$lapknot" rescore --db t.db > out3.txt 2> err3.txt || fail "rescore exited $?"
    grep -q '^rescore: attempt 1 (1 of 2)$' err3.txt && grep -q '^rescore: attempt 2 (2 of 2)$' err3.txt || fail "rescore: no line per attempt"
    "$lapknot" rescore --quiet --db t.db > out4.txt 2> err4.txt || fail "rescore --quiet exited $?"
    [ ! -s err4.txt ] || fail "rescore --quiet wrote to stderr"
    # review show --pictures replays the attempt to its final knot: a line each second of it (where
    # this machine can render offscreen at all).
    "$lapknot" review show 1 --pictures pic --db t.db > out5.txt 2> err5.txt
    code=$?
    if ! grep -q 'cannot render offscreen' err5.txt; then
      [ "$code" -eq 0 ] || fail "review show --pictures exited $code"
      [ "$(grep -c '^review show: replaying attempt 1: [12] s of 2.5 s$' err5.txt)" -eq 2 ] || fail "review show: no line a second"
    fi
    ;;
  review_not_measured)
    # Issue 27: a metric the attempt could not measure (the left hand makes no movement in 2.5 s,
    # so there is no smoothness per movement) is stored as null and shown as "not measured", not 0.
    new_trainee
    "$lapknot" train --trainee 1 $devices --duration 2.5 --quiet --db t.db > out.txt 2> err.txt || fail "train exited $?"
    "$lapknot" review show 1 --db t.db > review.txt 2> err2.txt || fail "review show exited $?"
    grep -q '^  left.movements  *0.000 count$' review.txt || fail "the left hand moved: the case tests nothing"
    grep -q '^  left.sparc_per_movement  *not measured $' review.txt || fail "left.sparc_per_movement not shown as not measured"
    grep -q '^  right.sparc_per_movement  *-[0-9.]* $' review.txt || fail "a measured metric lost its value"
    ;;
  study_progress)
    # The stability map: a line per cell when stderr is a file, one line rewritten in place (\r)
    # on a terminal (script gives it a pseudo-terminal), none with --quiet.
    "$lapknot" study --quick --no-precision --out s > out.txt 2> err.txt || fail "study exited $?"
    cells=$(sed -n 's/^stability: \([0-9]*\) cells.*/\1/p' out.txt)
    [ "$(grep -c '^[0-9]* nodes, E .* dt .* s$' err.txt)" -eq "$cells" ] || fail "not a line per cell ($cells)"
    script -qec "'$lapknot' study --quick --no-precision --out s > out2.txt" /dev/null > tty.txt || fail "study on a tty exited $?"
    [ "$(tr -cd '\n' < tty.txt | wc -c)" -eq 1 ] || fail "on a terminal, more than one line"
    [ "$(tr -cd '\r' < tty.txt | wc -c)" -ge "$cells" ] || fail "on a terminal, the line is not rewritten in place"
    "$lapknot" study --quick --no-precision --out s --quiet > out3.txt 2> err3.txt || fail "study --quiet exited $?"
    [ ! -s err3.txt ] || fail "--quiet wrote to stderr"
    cmp -s out.txt out3.txt || fail "stdout changed with --quiet"
    ;;
  *) fail "unknown case" ;;
esac
echo "ok ($case)"
