# The lapknot command end to end: exit codes, outputs and error messages a user meets. Not in the
# sanitizer build: these run whole sessions through the program, whose code the unit tests already
# run under the sanitizers, and they would multiply CI time.
if(LAPKNOT_SANITIZE)
  return()
endif()
set(lapknot_cli $<TARGET_FILE:lapknot>)
set(work ${CMAKE_CURRENT_BINARY_DIR}/work)
add_test(NAME cli.simulate_and_classify
         COMMAND sh -c "mkdir -p ${work} && '${lapknot_cli}' simulate '${PROJECT_SOURCE_DIR}/data/scenes/overhand-tighten.json' --out ${work}/o.json --quiet && '${lapknot_cli}' knot classify ${work}/o.json | grep -q '\"type\": *\"overhand\"'")
add_test(NAME cli.bad_scene_names_field
         COMMAND sh -c "mkdir -p ${work} && echo '{\"thread\": {\"material\": {\"length\": -1}}}' > ${work}/bad.json && ! '${lapknot_cli}' simulate ${work}/bad.json --out ${work}/x.json 2> ${work}/err.txt; test $? -eq 0 && grep -q 'thread.material.length' ${work}/err.txt")
add_test(NAME cli.exit_code_for_bad_input
         COMMAND sh -c "'${lapknot_cli}' simulate /nonexistent.json --out /tmp/x.json; test $? -eq 3")
add_test(NAME cli.exit_code_for_bad_usage
         COMMAND sh -c "'${lapknot_cli}' simulate; test $? -eq 2")
add_test(NAME cli.run_record_replay
         COMMAND sh -c "mkdir -p ${work} && '${lapknot_cli}' run '${PROJECT_SOURCE_DIR}/data/scenes/thread-handling.json' --left scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/thread-handling-expert-left.json' --right scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/thread-handling-expert-right.json' --record ${work}/a.lkrec > /dev/null && '${lapknot_cli}' replay ${work}/a.lkrec | grep -q 'matches the recorded final state' && '${lapknot_cli}' assess ${work}/a.lkrec --exercise thread-handling | grep -q '\"passed\": true'")
# The score's own verdict is the only "passed" indented by four spaces (criteria have eight).
add_test(NAME cli.needle_handoff_passes_and_holding_still_fails
         COMMAND sh -c "mkdir -p ${work} && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' run $d/scenes/needle-handoff.json --left scripted:$d/trajectories/needle-handoff-expert-left.json --right scripted:$d/trajectories/needle-handoff-expert-right.json --record ${work}/h.lkrec > /dev/null && '${lapknot_cli}' assess ${work}/h.lkrec --exercise needle-handoff > ${work}/h.json && grep -q '^    \"passed\": true' ${work}/h.json && grep -q 'needle.transfers' ${work}/h.json && '${lapknot_cli}' run $d/scenes/needle-handoff.json --left scripted:$d/trajectories/knot-tying-hold-left.json --right scripted:$d/trajectories/knot-tying-hold-right.json --record ${work}/still.lkrec > /dev/null && '${lapknot_cli}' assess ${work}/still.lkrec --exercise needle-handoff | grep -q '^    \"passed\": false'")
# The synthetic cohort at two attempts a trainee (the default 8 is the README's demo, about a minute).
# Its progress lines (issue 26.3) go to stderr: a line per attempt, per second of a tie, per cohort trainee.
# Its report is also the one cli.central.demo_same_report compares the PostgreSQL demo's with
# (tests/db: the fixture cli_demo; the folder and arguments in the global property lapknot_cli_demo).
set(cli_demo_args "--attempts 2 --cohort-attempts 2")
set_property(GLOBAL PROPERTY lapknot_cli_demo "${work}/demo" "${cli_demo_args}")
add_test(NAME cli.demo
         COMMAND sh -c "mkdir -p ${work} && rm -rf ${work}/demo && '${lapknot_cli}' demo --out ${work}/demo ${cli_demo_args} > ${work}/demo.txt 2> ${work}/demo-err.txt && grep -q 'cohort report written' ${work}/demo.txt && grep -q '^demo: Noa Novice (demo): attempt 2 of 2 of thread-handling$' ${work}/demo-err.txt && grep -q '^demo: Alex Expert (demo): tie-square-knot: 10 s of 600 s$' ${work}/demo-err.txt && grep -q '^demo: synthetic trainee 4 of 4: ' ${work}/demo-err.txt && grep -q 'Eve Expert (synthetic) *tie-single-throw: scores [0-9]*P [0-9]*P; times ' ${work}/demo.txt && test $(grep -c '(synthetic) *tie-single-throw: scores' ${work}/demo.txt) -eq 4 && grep -q 'Pat Plateau (synthetic)' ${work}/demo/cohort-report.html && grep -q 'Alex Expert (demo) *attempt 1 of tie-square-knot: .*square tied' ${work}/demo.txt && grep -q 'Noa Novice (demo) *attempt 1 of tie-square-knot: .*square tied, path [0-9.]* times the expert' ${work}/demo.txt && grep -q '<svg' ${work}/demo/cohort-report.html && '${lapknot_cli}' review list --db ${work}/demo/lapknot-demo.db | grep -q 'Noa Novice' && test $(stat -c %a ${work}/demo/lapknot-demo.db.key) = 600 && '${lapknot_cli}' assess $(ls ${work}/demo/lapknot-demo.db.recordings/trainee-1-thread-handling-*.lkrec | head -n 1) --exercise thread-handling --db ${work}/demo/lapknot-demo.db --require-signature | grep -q '\"signature\": \"verified\"'")
set_tests_properties(cli.demo cli.run_record_replay PROPERTIES TIMEOUT 600)
# COST (seconds, as measured): a fresh clone's ctest -j has no timing data and starts the long ones first.
set_tests_properties(cli.demo PROPERTIES COST 60 FIXTURES_SETUP cli_demo)
# A mistyped cohort option is refused (exit 2) before the old demo database is removed.
add_test(NAME cli.demo_bad_cohort_option_keeps_the_old_demo
         COMMAND sh -c "rm -rf ${work}/demo-keep && mkdir -p ${work}/demo-keep && echo old > ${work}/demo-keep/lapknot-demo.db && '${lapknot_cli}' demo --out ${work}/demo-keep --cohort-exercises tie-single 2> ${work}/demo-keep.txt; test $? -eq 2 && grep -q -- '--cohort-exercises: no exercise .tie-single. in .*(there are: tie-single-throw' ${work}/demo-keep.txt && grep -q old ${work}/demo-keep/lapknot-demo.db && '${lapknot_cli}' demo --out ${work}/demo-keep --cohort-attempts 31 2> ${work}/demo-keep.txt; test $? -eq 2 && grep -q -- '--cohort-attempts: expects a whole number from 1 to 30' ${work}/demo-keep.txt")
add_test(NAME cli.instrument_tie_single_throw
         COMMAND sh -c "'${lapknot_cli}' run '${PROJECT_SOURCE_DIR}/data/scenes/instrument-tie.json' --left scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/tie-single-left.json' --right scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/tie-single-right.json' | grep -q 'knot: overhand (first throw single (right)'")
# `lapknot knot classify` on the simulated frames of the FLS tie (double, single, single): the type
# and, from the frames, the throw sequence.
add_test(NAME cli.instrument_tie_fls_classify
         COMMAND sh -c "mkdir -p ${work} && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' run $d/scenes/instrument-tie-long.json --left scripted:$d/trajectories/tie-fls-left.json --right scripted:$d/trajectories/tie-fls-right.json --out ${work}/fls.json > /dev/null && '${lapknot_cli}' knot classify ${work}/fls.json > ${work}/fls-knot.json && grep -q '\"type\": *\"fls-intracorporeal\"' ${work}/fls-knot.json && grep -q 'first throw double (right); second throw single, alternating; third throw single, alternating' ${work}/fls-knot.json")
set_tests_properties(cli.instrument_tie_fls_classify PROPERTIES TIMEOUT 600 COST 25)
# Issue 22.5: `run --record` signs with the --db's key (made 0600 at first use); `assess` verifies it,
# refuses the recording with one byte changed (exit 3, naming the file) and refuses a key others
# may read.
add_test(NAME cli.signed_recording
         COMMAND sh -c "rm -rf ${work}/sig && mkdir -p ${work}/sig && cd ${work}/sig && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' run $d/scenes/thread-handling.json --left scripted:$d/trajectories/thread-handling-expert-left.json --right scripted:$d/trajectories/thread-handling-expert-right.json --record s.lkrec --db s.db > /dev/null && test $(stat -c %a s.db.key) = 600 && '${lapknot_cli}' assess s.lkrec --exercise thread-handling --db s.db > a.json && grep -q '\"signature\": \"verified\"' a.json && cp s.lkrec c.lkrec && printf Z | dd of=c.lkrec bs=1 seek=100000 count=1 conv=notrunc 2> /dev/null && '${lapknot_cli}' assess c.lkrec --exercise thread-handling --db s.db > c.json 2> c.txt; test $? -eq 3 && grep -q 'c.lkrec: signature: does not verify: the recording was changed after it was written' c.txt && chmod 644 s.db.key && '${lapknot_cli}' assess s.lkrec --exercise thread-handling --db s.db 2> k.txt; test $? -eq 3 && grep -q 's.db.key: recording key: has permissions 0644, wider than owner-only' k.txt")
# Issue 28.2: a recording cut short (here to 62% of its bytes, as by a power cut) has no end record.
# `replay` warns and exits 1; `assess` refuses to score it (exit 3) and never prints a pass.
set(handling_devices "--left scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/thread-handling-expert-left.json' --right scripted:'${PROJECT_SOURCE_DIR}/data/trajectories/thread-handling-expert-right.json'")
set(cut_recording "mkdir -p ${work} && '${lapknot_cli}' run '${PROJECT_SOURCE_DIR}/data/scenes/thread-handling.json' ${handling_devices} --record ${work}/whole.lkrec > /dev/null && head -c $(( $(stat -c %s ${work}/whole.lkrec) * 62 / 100 )) ${work}/whole.lkrec > ${work}/cut.lkrec")
add_test(NAME cli.replay_of_a_cut_recording_warns_and_fails
         COMMAND sh -c "${cut_recording} && '${lapknot_cli}' replay ${work}/cut.lkrec > ${work}/cut-replay.txt 2>&1; test $? -eq 1 && grep -q 'incomplete' ${work}/cut-replay.txt")
add_test(NAME cli.assess_refuses_a_cut_recording
         COMMAND sh -c "${cut_recording} && '${lapknot_cli}' assess ${work}/cut.lkrec --exercise thread-handling > ${work}/cut-assess.json 2> ${work}/cut-assess.txt; test $? -eq 3 && grep -q 'cut.lkrec: end record: .*incomplete' ${work}/cut-assess.txt && ! grep -q 'passed\": true' ${work}/cut-assess.json")
# Issue 28.2 and 28.12: `rescore` under an unchanged rubric skips the attempt (it aborted); a stored
# recording that no longer matches its checksum is refused by name (exit 3), the others rescored.
set(trained "rm -rf ${work}/rs && mkdir -p ${work}/rs && '${lapknot_cli}' trainee add --name T --cohort c --db ${work}/rs/t.db > /dev/null && '${lapknot_cli}' train --trainee 1 ${handling_devices} --db ${work}/rs/t.db > /dev/null")
add_test(NAME cli.rescore_under_an_unchanged_rubric_skips
         COMMAND sh -c "${trained} && '${lapknot_cli}' rescore --db ${work}/rs/t.db > ${work}/rs/out.txt 2>&1 && grep -q '1 already scored under the current rubric' ${work}/rs/out.txt")
add_test(NAME cli.rescore_refuses_a_recording_that_fails_its_checksum
         COMMAND sh -c "${trained} && for f in ${work}/rs/t.db.recordings/*.lkrec; do truncate -s -9 $f; done && '${lapknot_cli}' rescore --db ${work}/rs/t.db > ${work}/rs/out.txt 2>&1; test $? -eq 3 && grep -q 'attempt 1: .*does not match the checksum stored' ${work}/rs/out.txt")
set_tests_properties(cli.replay_of_a_cut_recording_warns_and_fails cli.assess_refuses_a_cut_recording
                     cli.rescore_under_an_unchanged_rubric_skips cli.rescore_refuses_a_recording_that_fails_its_checksum
                     PROPERTIES RESOURCE_LOCK cli_work)
# Issue 28.5 and 28.12: 1e999 in a scene, a thread-frames file and a curriculum is bad input (exit 3)
# naming the file and field (it was exit 4); a directory given as a JSON file is named as one.
add_test(NAME cli.out_of_range_numbers_are_bad_input
         COMMAND sh -c "mkdir -p ${work}/big && cd ${work}/big && sed 's/\"length\": *[0-9.e-]*/\"length\": 1e999/' '${PROJECT_SOURCE_DIR}/data/scenes/overhand-tighten.json' > scene.json && '${lapknot_cli}' simulate scene.json --out o.json 2> e1.txt; test $? -eq 3 && grep -q 'scene.json: thread.material.length: number out of range' e1.txt && echo '{\"points\": [[0,0,0],[1e999,0,0]]}' > knot.json && '${lapknot_cli}' knot classify knot.json 2> e2.txt; test $? -eq 3 && grep -q 'knot.json: points\\[1\\]\\[0\\]: number out of range' e2.txt && sed '0,/\"version\": 1/s//\"version\": 1e999/' '${PROJECT_SOURCE_DIR}/data/curricula/fls-knot-tying.json' > c.json && '${lapknot_cli}' assess x.lkrec --exercise thread-handling --curriculum c.json 2> e3.txt; test $? -eq 3 && grep -q 'c.json:[0-9]*: .*rubric.version: number out of range' e3.txt && '${lapknot_cli}' simulate . --out o.json 2> e4.txt; test $? -eq 3 && grep -q 'is a directory' e4.txt")
# Issue 28.4: real nylon at dt = 0.1 s (the allowed maximum) hung with 32% stretch and exit 0; the
# run's energy rose from 0 to 0.57 J with nothing driving the thread. Now exit 1 with the reason on
# stderr (even with --quiet) and the frames still written; the same scene at the bundled 1 ms passes.
add_test(NAME cli.simulate_flags_a_result_that_is_no_threads
         COMMAND sh -c "mkdir -p '${work}/coarse' && cd '${work}/coarse' && sed 's/\"dt\": *0.001/\"dt\": 0.1/' '${PROJECT_SOURCE_DIR}/data/scenes/hanging-thread.json' > coarse.json && grep -q '\"dt\": 0.1' coarse.json && '${lapknot_cli}' simulate coarse.json --out c.json --quiet 2> err.txt; test $? -eq 1 && grep -q 'not a real thread.s: the energy rose' err.txt && grep -q 'smaller dt' err.txt && grep -q '\"plausible\": *false' c.json && '${lapknot_cli}' simulate '${PROJECT_SOURCE_DIR}/data/scenes/hanging-thread.json' --out ok.json --quiet && grep -q '\"plausible\": *true' ok.json")

# Issue 28.3: `simulate` steps the thread alone, so a scene with an environment block is refused
# with the reason (exit 3), not run with its pad and instruments dropped.
add_test(NAME cli.simulate_refuses_a_scene_with_an_environment
         COMMAND sh -c "mkdir -p '${work}' && '${lapknot_cli}' simulate '${PROJECT_SOURCE_DIR}/data/scenes/knot-tying.json' --out '${work}/env.json' 2> '${work}/env-err.txt'; test $? -eq 3 && grep -q 'knot-tying.json: environment: lapknot simulate runs the thread alone' '${work}/env-err.txt' && test ! -e '${work}/env.json'")
# lapknot vary (issue 19.7): an unknown exercise names data/experts.json and the exercises it has;
# --count 0 is refused by option; both are usage errors (exit 2) before any session runs. One varied
# hand-off prints its row and the summary table.
add_test(NAME cli.vary_refuses_an_unknown_exercise_and_a_zero_count
         COMMAND sh -c "mkdir -p '${work}' && '${lapknot_cli}' vary tie-granny 2> '${work}/vary-err.txt'; test $? -eq 2 && grep -q 'EXERCISE: no expert run .tie-granny. in .*data/experts.json (there are: thread-handling, .*tie-fls-knot)' '${work}/vary-err.txt' && '${lapknot_cli}' vary needle-handoff --count 0 2> '${work}/vary-err.txt'; test $? -eq 2 && grep -q -- '--count: expects a number from 1' '${work}/vary-err.txt'")
add_test(NAME cli.vary_prints_a_row_per_run_and_a_summary
         COMMAND sh -c "mkdir -p '${work}' && '${lapknot_cli}' vary needle-handoff --count 1 --seed 7 > '${work}/vary.md' && grep -q '^| needle-handoff | 7 | left: tempo ' '${work}/vary.md' && grep -q '^| needle-handoff | 1 | [01]/1 | - |$' '${work}/vary.md'")
# Issue 28.10: a scene of 1e10 steps, a 65 MiB file and /dev/zero are bad input (exit 3) naming the
# limit; before, the scene was accepted and every JSON reader read /dev/zero until memory ran out.
add_test(NAME cli.unbounded_work_is_bad_input
         COMMAND sh -c "mkdir -p '${work}/limits' && cd '${work}/limits' && sed 's/\"duration\": *[0-9.e-]*/\"duration\": 1e5/; s/\"dt\": *[0-9.e-]*/\"dt\": 1e-5/' '${PROJECT_SOURCE_DIR}/data/scenes/overhand-tighten.json' > steps.json && '${lapknot_cli}' simulate steps.json --out o.json 2> e1.txt; test $? -eq 3 && grep -q 'steps.json: duration: .*allowed at most 10000000 steps' e1.txt && echo '{}' > big.json && truncate -s 65M big.json && '${lapknot_cli}' knot classify big.json 2> e2.txt; test $? -eq 3 && grep -q 'big.json: is 68157440 bytes; a file may have at most 67108864 bytes (64 MiB)' e2.txt && '${lapknot_cli}' simulate /dev/zero --out o.json 2> e3.txt; test $? -eq 3 && grep -q '/dev/zero: is not a regular file' e3.txt && rm -f big.json")
# Issue 28.10: a session longer than its recording could hold (two hours) is refused as a bad
# command line (exit 2), naming the option and its range.
add_test(NAME cli.run_duration_is_bounded
         COMMAND sh -c "'${lapknot_cli}' run '${PROJECT_SOURCE_DIR}/data/scenes/thread-handling.json' --right 'scripted:${PROJECT_SOURCE_DIR}/data/trajectories/circle.json' --duration 7201 2> '${work}/duration.txt'; test $? -eq 2 && grep -qF -- '--duration: must be in (0, 7200] s' '${work}/duration.txt'")
# Issue 28.7: a trainee name or review comment that is not UTF-8 (byte 0xFF) is refused naming the
# field (exit 3); before, it was stored and broke the cohort's JSON and xAPI exports (exit 4).
add_test(NAME cli.text_that_is_not_utf8_is_refused
         COMMAND sh -c "rm -rf '${work}/utf8' && mkdir -p '${work}/utf8' && cd '${work}/utf8' && '${lapknot_cli}' trainee add --name \"$(printf 'Ada \\377')\" --cohort c --db t.db 2> e1.txt; test $? -eq 3 && grep -q 'trainee: name: is not valid UTF-8 text (byte 0xFF at offset 4)' e1.txt && '${lapknot_cli}' trainee add --name 'Zoë' --cohort c --db t.db > /dev/null && '${lapknot_cli}' report cohort --cohort c --format json --db t.db | grep -q '\"Zoë\"'")
# Issue 28.8: a damaged database (a table or column missing, a review with OSATS 9 or an override
# of 500, progress counts that disagree, a zeroed index page, a 0-byte file) is refused naming the
# file and the table or column (exit 3): before, exit 4, a report showing 500, `train` storing into
# the damaged file, or a reader turning the empty file into a database. One ctest entry per case.
foreach(damage missing_table missing_column review_out_of_range progress_counts damaged_index empty_file
               user_version readers_change_nothing)
  add_test(NAME cli.damaged_database.${damage}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/damaged_database.sh ${lapknot_cli} ${PROJECT_SOURCE_DIR}/data ${work} ${damage})
endforeach()
# The virtual trainee's commands refuse bad options by name (exit 2) before any session runs: a
# throw plan that is none, a seed that is not a number, a cohort of one, an unknown exercise.
add_test(NAME cli.virtual_trainee_bad_options
         COMMAND sh -c "mkdir -p '${work}' && '${lapknot_cli}' ties ${CMAKE_SOURCE_DIR}/data/scenes/instrument-tie.json --tie 3R 2> '${work}/vt-err.txt'; test $? -eq 2 && grep -q -- '--tie: .3R. is not a throw plan' '${work}/vt-err.txt' && '${lapknot_cli}' run ${CMAKE_SOURCE_DIR}/data/scenes/instrument-tie.json --tie single --seed -4 2> '${work}/vt-err.txt'; test $? -eq 2 && grep -q -- '--seed: must be a whole number' '${work}/vt-err.txt' && '${lapknot_cli}' study validity --trainees 1 2> '${work}/vt-err.txt'; test $? -eq 2 && grep -q -- '--trainees: expects a number from 2' '${work}/vt-err.txt' && '${lapknot_cli}' study validity --exercise nope 2> '${work}/vt-err.txt'; test $? -eq 2 && grep -q -- '--exercise: no exercise .nope.' '${work}/vt-err.txt'")
# Issue 28: a fuzz driver per input file kind, in its short mode (300 cases a kind, a few seconds
# each); `lapknot fuzz KIND --cases 100000` is the long mode. Each passes only when every case ended
# as a clean reject or an accept that worked; the self-test shows each other outcome is counted.
foreach(kind scene trajectory curriculum result recording database)
  add_test(NAME cli.fuzz.${kind} COMMAND ${lapknot_cli} fuzz ${kind} --cases 300 --seed 1)
endforeach()
add_test(NAME cli.fuzz.counts_every_outcome
         COMMAND sh -c "mkdir -p '${work}' && rm -rf '${work}/fuzz-self' && '${lapknot_cli}' fuzz selftest --cases 10 --timeout 0.5 --keep '${work}/fuzz-self' > '${work}/fuzz-self.txt'; test $? -eq 1 && test -f '${work}/fuzz-self/selftest-case-3.txt' && grep -q 'selftest: 10 cases .*: 2 clean rejects, 2 accepted, 2 internal errors, 2 crashes, 2 hangs' '${work}/fuzz-self.txt' && grep -q 'case 3: crashes: signal Segmentation fault' '${work}/fuzz-self.txt' && '${lapknot_cli}' fuzz sceen 2> '${work}/fuzz-err.txt'; test $? -eq 2 && grep -q \"KIND: 'sceen' is not one of scene, trajectory, curriculum, result, recording, database, all\" '${work}/fuzz-err.txt'")
# Issue 28.12: recordings no attempt names (a session killed before its attempt was stored) are
# listed, and --remove deletes only those older than --older-than minutes, never the attempts' own.
add_test(NAME cli.db_orphans_lists_and_removes_old_ones
         COMMAND sh -c "${trained} && cd ${work}/rs && r=$(ls t.db.recordings/*.lkrec) && cp $r t.db.recordings/killed.lkrec && touch -d '2 hours ago' t.db.recordings/killed.lkrec && cp $r t.db.recordings/fresh.lkrec && '${lapknot_cli}' db orphans --db t.db > o1.txt && grep -q 'orphan recordings in t.db.recordings: 2 (1 recent)' o1.txt && '${lapknot_cli}' db orphans --db t.db --remove > o2.txt && grep -q 'killed.lkrec  removed' o2.txt && test ! -e t.db.recordings/killed.lkrec && test -e t.db.recordings/fresh.lkrec && test -e $r && '${lapknot_cli}' db orphans --db t.db --older-than 0 2> o3.txt; test $? -eq 2 && grep -q -- '--older-than: expects a whole number of minutes from 1 to 525600' o3.txt")
set_tests_properties(cli.db_orphans_lists_and_removes_old_ones PROPERTIES RESOURCE_LOCK cli_work)
# Issue 31: `train --guidance` takes off, stage or full (exit 2 otherwise, before any session); the
# bundled guided single throw runs at its first stage and says what is left of it; `full` on an
# exercise that declares no guidance is refused by name (exit 2).
add_test(NAME cli.train_guidance
         COMMAND sh -c "rm -rf '${work}/guided' && mkdir -p '${work}/guided' && cd '${work}/guided' && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' train --trainee 1 --guidance half --curriculum $d/curricula/guided-ties.json --db g.db 2> err.txt; test $? -eq 2 && grep -q -- \"--guidance: 'half' is not a guidance choice (allowed: off, stage, full)\" err.txt && '${lapknot_cli}' trainee add --name G --cohort g --db g.db > /dev/null && '${lapknot_cli}' train --trainee 1 --db g.db --curriculum $d/curricula/guided-ties.json --left scripted:$d/trajectories/tie-single-left.json --right scripted:$d/trajectories/tie-single-right.json > out.txt && grep -q 'guidance: level 1.00 (stage 1 of 3: 1 more pass at it to move on)' out.txt && '${lapknot_cli}' train --trainee 1 --db g.db --curriculum $d/curricula/fls-knot-tying.json --guidance full --left scripted:$d/trajectories/thread-handling-expert-left.json --right scripted:$d/trajectories/thread-handling-expert-right.json 2> full.txt; test $? -eq 2 && grep -q \"declares no guidance (allowed for it: off, stage)\" full.txt")
# Issue 26.1 and 26.3: how a session with a person ends (--duration, the streams' end, SIGINT and
# SIGTERM sent by the script), each replayed bit for bit; `train` storing an interrupted attempt as
# incomplete or discarding it; a live device without --realtime refused; progress lines on stderr
# and none with --quiet. One ctest entry per case, a few seconds each (the signalled ones are paced).
foreach(ending run_duration run_stream_end run_goal_met train_goal_met run_sigint run_sigterm train_duration train_sigint train_sigint_discard
               live_device_unpaced progress review_not_measured study_progress)
  add_test(NAME cli.session_endings.${ending}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/session_endings.sh ${lapknot_cli} ${PROJECT_SOURCE_DIR}/data ${work} ${ending})
endforeach()
# Guidance along the virtual trainee's planned path (issue 31): the physics is the same with it (the
# square tie's hash), the run says how it guided; a reference that is not a plan is refused (exit 2).
add_test(NAME cli.run_guidance_reference_planned
         COMMAND sh -c "mkdir -p ${work} && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' run $d/scenes/instrument-tie-long.json --tie square --seed 1 --guidance-reference planned > ${work}/planned.txt && grep -q 'final state hash 6684fbddbe5c9f83' ${work}/planned.txt && grep -q '^guidance: level 1.00, on ' ${work}/planned.txt")
set_tests_properties(cli.run_guidance_reference_planned PROPERTIES LABELS slow TIMEOUT 600)
add_test(NAME cli.run_guidance_reference_refused
         COMMAND sh -c "mkdir -p ${work} && d='${PROJECT_SOURCE_DIR}/data' && '${lapknot_cli}' run $d/scenes/instrument-tie-long.json --tie square --guidance-reference expert 2> ${work}/reference-err.txt; test $? -eq 2 && grep -q -- \"--guidance-reference: 'expert': allowed: planned or planned:PLAN\" ${work}/reference-err.txt && '${lapknot_cli}' run $d/scenes/thread-handling.json --left scripted:$d/trajectories/still.json --guidance-reference planned 2> ${work}/reference-err2.txt; test $? -eq 2 && grep -q 'planned needs a plan: give --tie PLAN, --exercise ID or planned:PLAN' ${work}/reference-err2.txt && '${lapknot_cli}' run $d/scenes/thread-handling.json --left scripted:$d/trajectories/still.json --guidance-reference planned:3R 2> ${work}/reference-err3.txt; test $? -eq 2 && grep -q -- '--guidance-reference: .3R. is not a throw plan' ${work}/reference-err3.txt")
