#!/usr/bin/env sh
# The lapknot program against the central database (issue 24), one case per ctest entry:
#   cli_central.sh LAPKNOT DATA_DIR WORK_DIR PG_STATE CASE
# PG_STATE is the test cluster's state file (pg_cluster.sh); each case works in a schema of its own.
set -u
lapknot=$1 data=$2 work=$3 state=$4 case=$5
fail() { echo "cli_central $case: $*" >&2; exit 1; }
[ -f "$state" ] || fail "no PostgreSQL test cluster ($state missing): did db_postgres_cluster_start fail?"
socket=$(head -n 1 "$state")
schema="cli_$case"
psql -X -q -h "$socket" -U lapknot -d lapknot_test -v ON_ERROR_STOP=1 \
  -c "DROP SCHEMA IF EXISTS $schema CASCADE" -c "CREATE SCHEMA $schema" > /dev/null || fail "cannot make schema $schema"
central="host=$socket dbname=lapknot_test user=lapknot options='-csearch_path=$schema'"
# The same database as a URL (the socket directory percent-encoded as the host).
url="postgresql://lapknot@$(printf %s "$socket" | sed 's|/|%2F|g')/lapknot_test?options=-csearch_path%3D$schema"
dir="$work/$case"
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir" || fail "cannot make $dir"
devices="--left scripted:$data/trajectories/thread-handling-expert-left.json --right scripted:$data/trajectories/thread-handling-expert-right.json"
# The programme's recording key, which its simulators share (docs/recording.md, "Signatures"), in
# the case's folder: a test writes nothing into ~/.local/share.
export LAPKNOT_KEY="$dir/recording.key"

case "$case" in
  migrate_twice)
    # A site's SQLite history (2 trainees, 3 attempts, a review) into the central database, twice.
    "$lapknot" trainee add --name "Ada" --cohort c --id S-1 --db site.db > /dev/null || fail "trainee add"
    "$lapknot" trainee add --name "Bob" --cohort c --db site.db > /dev/null || fail "trainee add"
    for t in 1 1 2; do "$lapknot" train --trainee $t $devices --db site.db > /dev/null || fail "train"; done
    "$lapknot" review annotate 2 --instructor "Dr. A" --osats 4,4,3,5,4,4,3 --override 55 --db site.db > /dev/null || fail "annotate"
    "$lapknot" db migrate --from site.db --to "$url" > first.txt || fail "first migrate failed"
    grep -q '^attempts: 3 copied, 0 already there$' first.txt || fail "first migrate: $(cat first.txt)"
    "$lapknot" db migrate --from site.db --to "$url" > second.txt || fail "second migrate failed"
    grep -q '^attempts: 0 copied, 3 already there$' second.txt || fail "second migrate: $(cat second.txt)"
    grep -q '^reviews: 0 copied, 1 already there$' second.txt || fail "second migrate: $(cat second.txt)"
    # The same cohort report from either database (the CSV has no database name and no time).
    "$lapknot" report cohort --cohort c --format csv --db site.db > site.csv
    "$lapknot" report cohort --cohort c --format csv --db "$url" > central.csv
    cmp -s site.csv central.csv || fail "the reports differ: $(diff site.csv central.csv)"
    test "$("$lapknot" review list --db "$central" | grep -c ' thread-handling ')" -eq 3 || fail "review list"
    ;;
  password_refused)
    "$lapknot" trainee list --db "postgresql://lapknot:hunter2@$(printf %s "$socket" | sed 's|/|%2F|g')/lapknot_test" 2> err.txt
    test $? -eq 2 || fail "a password in the URL was not refused as a usage error"
    grep -q -- '--db: the PostgreSQL target carries a password.*~/.pgpass' err.txt || fail "$(cat err.txt)"
    ! grep -q hunter2 err.txt || fail "the error repeats the password"
    "$lapknot" trainee list --db "postgresql://lapknot:hunter2@db.example.org/x" 2> /dev/null; test $? -eq 2 || fail "exit code"
    ;;
  server_unreachable)
    "$lapknot" trainee list --db "host=$dir/no-server dbname=x user=u" 2> err.txt; code=$?
    test $code -eq 3 || fail "exit $code: $(cat err.txt)"
    grep -q "cannot connect: .*$dir/no-server.*check that the server is running" err.txt || fail "$(cat err.txt)"
    ;;
  concurrent_trains)
    # Eight `lapknot train` processes (two per trainee) while an instructor annotates and a director
    # exports, all on the central database: every attempt stored once, progress counting each
    # (test_concurrency.cpp does the same through the library on both engines, in a tenth of the time).
    db=$central
    for t in 1 2 3 4; do "$lapknot" trainee add --name "T$t" --cohort c --db "$db" > /dev/null || fail "trainee add"; done
    "$lapknot" train --trainee 1 $devices --db "$db" > /dev/null || fail "train"
    pids=""
    for w in 1 2 3 4 5 6 7 8; do
      "$lapknot" train --trainee $(( (w - 1) % 4 + 1 )) $devices --db "$db" > "train-$w.txt" 2>&1 & pids="$pids $!"
    done
    ( for k in 1 2 3; do "$lapknot" review annotate 1 --instructor "Dr. Shared" --osats 4,4,3,5,4,4,3 --db "$db" || exit 1; done ) > annotate.txt 2>&1 & pids="$pids $!"
    ( for k in 1 2 3 4 5; do "$lapknot" report cohort --cohort c --format csv --db "$db" > "export-$k.csv" || exit 1; done ) 2> export.txt & pids="$pids $!"
    for p in $pids; do wait "$p" || fail "a process failed: $(cat train-*.txt annotate.txt export.txt)"; done
    test "$("$lapknot" review list --db "$db" | grep -c ' thread-handling ')" -eq 9 || fail "attempts: $("$lapknot" review list --db "$db")"
    "$lapknot" report cohort --cohort c --format csv --db "$db" > final.csv
    # Trainee 1: 3 attempts, the others 2, and each progress row counts them (attempts and passes).
    grep -q '^1,,T1,c,thread-handling,[a-z]*,3,3,' final.csv || fail "$(cat final.csv)"
    for t in 2 3 4; do grep -q "^$t,,T$t,c,thread-handling,[a-z]*,2,2," final.csv || fail "$(cat final.csv)"; done
    "$lapknot" review show 1 --db "$db" | grep -c 'Dr. Shared' > reviews.txt
    test "$(cat reviews.txt)" -ge 3 || fail "reviews: $(cat reviews.txt)"
    ;;
  recordings_from_another_machine)
    # Trained on "machine A" (its recordings in a/lapknot-recordings), rescored from "machine B"
    # after A's files are gone: the copy in the central database is used, and verified.
    mkdir -p a b
    ( cd a && "$lapknot" trainee add --name T --cohort c --db "$central" > /dev/null && "$lapknot" train --trainee 1 $devices --db "$central" > train.txt ) || fail "train on a"
    grep -q 'recording stored in the database' a/train.txt || fail "$(cat a/train.txt)"
    rm -rf a/lapknot-recordings
    ( cd b && "$lapknot" rescore --db "$central" > out.txt 2>&1 ) || fail "rescore on b: $(cat b/out.txt)"
    grep -q '1 already scored under the current rubric, 0 skipped' b/out.txt || fail "$(cat b/out.txt)"
    ls b/lapknot-recordings/by-checksum/*.lkrec > /dev/null || fail "no copy fetched"
    # The copy on b is damaged: rescore refuses it by name (the checksum still guards it).
    for f in b/lapknot-recordings/by-checksum/*.lkrec; do truncate -s -9 "$f"; done
    ( cd b && "$lapknot" rescore --db "$central" > out.txt 2>&1 ); test $? -eq 3 || fail "a damaged copy was used: $(cat b/out.txt)"
    grep -q 'does not match the checksum stored' b/out.txt || fail "$(cat b/out.txt)"
    # Without the database's copy (and no file), the attempt is skipped as missing.
    rm -rf b/lapknot-recordings
    psql -X -q -h "$socket" -U lapknot -d lapknot_test -c "SET search_path = $schema" -c "DELETE FROM recording_parts" -c "DELETE FROM recordings" > /dev/null
    ( cd b && "$lapknot" rescore --db "$central" > out.txt 2>&1 ) || fail "$(cat b/out.txt)"
    grep -q '1 skipped (recording missing' b/out.txt || fail "$(cat b/out.txt)"
    ;;
  demo_same_report)
    # The demo against PostgreSQL writes the report the SQLite demo writes (the database's name and
    # the time of writing aside). The SQLite demo is tests/apps' cli.demo (ctest runs it first: the
    # fixture cli_demo), whose folder and arguments come in LAPKNOT_CLI_DEMO_DIR and _ARGS.
    sqlite=${LAPKNOT_CLI_DEMO_DIR:-} args=${LAPKNOT_CLI_DEMO_ARGS:-}
    [ -f "$sqlite/cohort-report.html" ] || fail "no SQLite demo report in '$sqlite' (cli.demo writes it)"
    "$lapknot" demo --out central $args --db "$url" > central.txt || fail "the PostgreSQL demo failed"
    timeless() { sed -E 's/[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]+Z//g; s/Generated [^<]*//g' "$1/cohort-report.html"; }
    timeless "$sqlite" > sqlite.html
    timeless central > central.html
    cmp -s sqlite.html central.html || fail "the reports differ: $(diff sqlite.html central.html | head -20)"
    grep -q 'cohort report written' central.txt || fail "$(cat central.txt)"
    "$lapknot" demo --out central $args --db "$url" 2> again.txt; test $? -eq 3 || fail "a second demo into the same database"
    grep -q 'holds 6 trainees; the demo needs an empty PostgreSQL database' again.txt || fail "$(cat again.txt)"
    ;;
  *) fail "unknown case" ;;
esac
psql -X -q -h "$socket" -U lapknot -d lapknot_test -c "DROP SCHEMA $schema CASCADE" > /dev/null
