#!/bin/sh
# Issue 28.8: lapknot commands on a damaged database, one case per ctest entry.
#   sh damaged_database.sh LAPKNOT DATA_DIR WORK_DIR CASE
# Every case edits a fresh database behind lapknot's back (with the sqlite3 shell, checks
# ignored, as another tool could) and expects a clear refusal: exit 3, the file and the table or
# column named. Before the fix these gave exit 4, went on writing, or showed a score of 500.
set -u
lapknot=$1 data=$2 work=$3 case=$4
dir="$work/damaged-$case"
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir" || exit 1

fail() { echo "FAIL ($case): $*"; for f in err*.txt; do [ -f "$f" ] && sed "s/^/  $f: /" "$f"; done; exit 1; }
# expect_refused TEXT COMMAND...: the command exits 3 and its error holds TEXT.
n=0
expect_refused() {
  text=$1; shift
  n=$((n + 1))
  "$@" > "out$n.txt" 2> "err$n.txt"
  code=$?
  [ "$code" -eq 3 ] || fail "'$*' exited $code, expected 3"
  grep -qF -- "$text" "err$n.txt" || fail "'$*' did not say: $text"
}
new_database() {
  "$lapknot" trainee add --name Ada --cohort c --db t.db > /dev/null || fail "trainee add"
  sqlite3 t.db "
    INSERT INTO curricula (name, version, content_hash, path, loaded_at)
      VALUES ('c', '1', 'h', 'c.json', '2026-01-01T00:00:00.000Z');
    INSERT INTO attempts (trainee_id, exercise_id, curriculum_hash, started_at, ended_at, recording_path,
        recording_checksum, metrics_json, score, passed, rubric_version, score_breakdown_json, knot_type,
        throw_sequence_json)
      VALUES (1, 'e', 'h', '2026-01-01T00:00:00.000Z', '2026-01-01T00:01:00.000Z', 'r.lkrec', 'x', '{}', 70, 1,
        'r1', '{}', 'square', '[]');
    INSERT INTO progress VALUES (1, 'e', 'open', 1, 1, 1, NULL, '2026-01-01T00:01:00.000Z');
    INSERT INTO instructors (name, created_at) VALUES ('Dr. H', '2026-01-01T00:00:00.000Z');
    INSERT INTO reviews (attempt_id, instructor_id, osats_1, osats_2, osats_3, osats_4, osats_5, osats_6, osats_7,
        comment, created_at, override_score, override_instructor_id, override_at)
      VALUES (1, 1, 4, 4, 4, 4, 4, 4, 4, '', '2026-01-01T00:02:00.000Z', 80, 1, '2026-01-01T00:02:00.000Z');" ||
    fail "sqlite3 insert"
  # The control: the database as lapknot wrote it reads fine.
  "$lapknot" report cohort --cohort c --format csv --db t.db > report.csv || fail "the intact database was refused"
}
edit() { sqlite3 t.db "PRAGMA ignore_check_constraints = ON; $1" || fail "sqlite3 $1"; }

case $case in
  missing_table)
    new_database
    edit "DROP TABLE attempt_scores"
    expect_refused "t.db: table attempt_scores: is missing" "$lapknot" review list --db t.db
    expect_refused "t.db: table attempt_scores: is missing" "$lapknot" trainee add --name Bo --cohort c --db t.db
    ;;
  missing_column)
    new_database
    edit "ALTER TABLE reviews DROP COLUMN comment"
    expect_refused "t.db: reviews.comment: column is missing" "$lapknot" report cohort --cohort c --format json --db t.db
    expect_refused "t.db: reviews.comment: column is missing" "$lapknot" trainee list --db t.db
    ;;
  review_out_of_range)
    new_database
    edit "UPDATE reviews SET override_score = 500"
    expect_refused "t.db: reviews.override_score: review 1 has 500.0; allowed: a number from 0 to 100, or none" \
      "$lapknot" report cohort --cohort c --format csv --db t.db
    edit "UPDATE reviews SET override_score = 80, osats_3 = 9"
    expect_refused "t.db: reviews.osats_3: review 1 has 9; allowed: a whole number from 1 to 5" \
      "$lapknot" review show 1 --db t.db
    ;;
  progress_counts)
    new_database
    edit "UPDATE progress SET total_passes = 5"
    expect_refused "t.db: progress.total_passes: row (trainee 1, exercise 'e') has 5 with consecutive_passes 1 and attempts 1" \
      "$lapknot" progress --trainee 1 --db t.db
    ;;
  damaged_index)
    # A zeroed index page that `train` never touches: before, the attempt was stored regardless.
    "$lapknot" trainee add --name Ada --cohort c --db t.db > /dev/null || fail "trainee add"
    page_size=$(sqlite3 t.db "PRAGMA page_size") || fail "page size"
    root=$(sqlite3 t.db "SELECT rootpage FROM sqlite_master WHERE name = 'trainees_by_cohort'") || fail "root page"
    dd if=/dev/zero of=t.db bs="$page_size" seek=$((root - 1)) count=1 conv=notrunc 2> /dev/null || fail "dd"
    expect_refused "t.db: PRAGMA quick_check: " "$lapknot" train --trainee 1 \
      --left "scripted:$data/trajectories/thread-handling-expert-left.json" \
      --right "scripted:$data/trajectories/thread-handling-expert-right.json" --db t.db
    grep -qF "lapknot writes nothing into it" err$n.txt || fail "no remedy given"
    [ ! -e t.db.recordings ] || fail "a session ran and was recorded"
    ;;
  empty_file)
    # Before: a command that only reads made the 0-byte file a lapknot database.
    : > e.db
    expect_refused "e.db: is empty: no lapknot database here" "$lapknot" review list --db e.db
    expect_refused "e.db: is empty" "$lapknot" progress --trainee 1 --db e.db
    expect_refused "e.db: is empty" "$lapknot" report cohort --cohort c --format csv --db e.db
    [ ! -s e.db ] || fail "e.db is no longer empty"
    [ "$(ls e.db*)" = "e.db" ] || fail "a reader made files: $(ls e.db*)"
    ;;
  user_version)
    # Found by `lapknot fuzz database`: a user_version of -1 read strings from NULL (exit 4), and one
    # older than the tables ran a migration that failed on them (exit 4, "table ... already exists").
    new_database
    edit "PRAGMA user_version = -1"
    expect_refused "t.db: PRAGMA user_version: is -1, not a lapknot schema version" "$lapknot" trainee list --db t.db
    expect_refused "t.db: PRAGMA user_version: is -1" "$lapknot" trainee add --name Bo --cohort c --db t.db
    edit "PRAGMA user_version = 1"
    expect_refused "t.db: PRAGMA user_version: migration from schema version 1 to" "$lapknot" progress --trainee 1 --db t.db
    expect_refused "its tables are not those of schema version 1" "$lapknot" trainee add --name Bo --cohort c --db t.db
    [ "$(sqlite3 t.db 'SELECT count(*) FROM trainees')" = 1 ] || fail "a trainee was added"
    ;;
  readers_change_nothing)
    new_database
    cp t.db before.db
    "$lapknot" review list --db t.db > /dev/null || fail "review list"
    "$lapknot" review show 1 --db t.db > /dev/null || fail "review show"
    "$lapknot" progress --trainee 1 --db t.db > /dev/null || fail "progress"
    "$lapknot" report cohort --cohort c --format xapi --db t.db > /dev/null || fail "report"
    cmp -s t.db before.db || fail "a command that only reads changed t.db"
    ;;
  *) fail "unknown case" ;;
esac
echo "ok ($case)"
