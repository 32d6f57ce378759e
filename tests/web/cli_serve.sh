#!/bin/sh
# `lapknot user add|list` and `lapknot serve` end to end: users made by the command (password on
# standard input), the server on 127.0.0.1 at a free port (port 0, read from its first line), a
# browser-like login with curl's cookie jar, the role's landing page, SIGTERM ending it with exit 0;
# usage errors exit 2 naming the option; an attempt trained by `lapknot train` shows its pictures
# (rendered offscreen from the recording) and is rescored from the command line and from the
# browser, each audited. Usage: cli_serve.sh LAPKNOT DATA WORKDIR
set -eu
lapknot=$1
data=$2
work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
fail() { echo "FAIL: $*" >&2; [ -f serve.out ] && cat serve.out >&2; exit 1; }

"$lapknot" trainee add --name "Ada Lovelace" --cohort 2026 --id S-001 --db w.db > /dev/null
"$lapknot" train --trainee S-001 --left scripted:$data/trajectories/thread-handling-expert-left.json \
  --right scripted:$data/trajectories/thread-handling-expert-right.json --db w.db > /dev/null || fail "train"
echo 'a long password' | "$lapknot" user add --name ada --role trainee --trainee S-001 --db w.db | grep -q "added user 1: ada (trainee)" || fail "user add trainee"
echo 'another password' | "$lapknot" user add --name halsted --role instructor --cohorts 2026,2025 --db w.db > /dev/null || fail "user add instructor"
# a review from the command line is audited too: no user, the account and the instructor named
"$lapknot" review annotate 1 --instructor "Dr. Osler" --override 55 --reason "slipped on the video" --db w.db > /dev/null
sqlite3 w.db "SELECT action, attempt_id, quote(user_id), detail FROM audit_log WHERE action = 'review'" > audit.txt
grep -q "^review|1|NULL|command line (account .*) as Dr. Osler: override 55.0 replacing [0-9.]* because slipped on the video;\$" audit.txt \
  || fail "command-line review not audited: $(cat audit.txt)"
# a rescore from the command line is audited the same way: --as names who; the rubric is newer in a
# copy of the curriculum (the thread-handling exercise's rubric is its first "version"), beside the
# scenes it names (../scenes/)
mkdir curricula && ln -s "$data/scenes" scenes
sed '0,/"version": 1/s//"version": 2/' "$data/curricula/fls-knot-tying.json" > curricula/v2.json
sed '0,/"version": 1/s//"version": 3/' "$data/curricula/fls-knot-tying.json" > curricula/v3.json
"$lapknot" rescore --curriculum curricula/v2.json --as "Dr. Osler" --db w.db > rescore.txt 2> /dev/null || fail "rescore: $(cat rescore.txt)"
grep -q "^rescored 1 attempt(s)" rescore.txt || fail "rescore: $(cat rescore.txt)"
sqlite3 w.db "SELECT action, attempt_id, quote(user_id), detail FROM audit_log WHERE action = 'rescore'" > audit.txt
grep -Eq "^rescore\|1\|NULL\|command line \(account .*\) as Dr. Osler: rubric 1 -> 2, score [0-9.]+ -> [0-9.]+, (passed|failed) -> (passed|failed); the override 55.0 still applies\$" audit.txt \
  && [ "$(wc -l < audit.txt)" -eq 1 ] || fail "command-line rescore not audited once: $(cat audit.txt)"
"$lapknot" user list --db w.db > list.txt
grep -q "halsted *instructor *2025, 2026" list.txt || fail "user list: $(cat list.txt)"
grep -q 'argon2' list.txt && fail "user list shows a hash"
sqlite3 w.db "SELECT password_hash FROM users WHERE name = 'ada'" | grep -q '^\$argon2id\$v=19\$m=65536,t=2' || fail "not Argon2id"
sqlite3 w.db "SELECT count(*) FROM users WHERE password_hash LIKE '%long password%'" | grep -qx 0 || fail "password stored"

# usage errors: exit 2, the option named, nothing added
set +e
echo 'a long password' | "$lapknot" user add --name x --role owner --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 2 ] && grep -q -- "--role: is 'owner'; allowed: trainee, instructor, director, admin" err.txt || fail "bad role: $code $(cat err.txt)"
set +e
echo 'short' | "$lapknot" user add --name x --role director --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 3 ] && grep -q "password: must have at least 8 characters" err.txt || fail "short password: $code $(cat err.txt)"
set +e
echo 'a long password' | "$lapknot" user add --name x --role director --cohorts 2026 --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 2 ] && grep -q -- "--cohorts: is only for an instructor user" err.txt || fail "director cohorts: $code $(cat err.txt)"
set +e
"$lapknot" serve --listen 127.0.0.1:http --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 2 ] && grep -q -- "--listen: port must be a whole number" err.txt || fail "bad listen: $code $(cat err.txt)"
sqlite3 w.db "SELECT count(*) FROM users" | grep -qx 2 || fail "a refused user add added a user"
set +e
"$lapknot" report xapi --cohort 2026 --lrs http://127.0.0.1:1/xapi --auth k:s --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 2 ] && grep -q -- "--auth: credentials never go on the command line" err.txt || fail "--auth: $code $(cat err.txt)"
set +e
LAPKNOT_LRS_AUTH=k:s "$lapknot" report xapi --cohort 2026 --lrs http://127.0.0.1:1/xapi --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 3 ] && grep -q "LRS http://127.0.0.1:1/xapi: POST statements: cannot reach it" err.txt || fail "no LRS: $code $(cat err.txt)"

"$lapknot" serve --listen 127.0.0.1:0 --curriculum curricula/v3.json --db w.db > serve.out 2>&1 &
pid=$!
for i in $(seq 50); do grep -q "^lapknot serve: http://" serve.out && break; sleep 0.1; done
url=$(sed -n 's|^lapknot serve: \(http://127.0.0.1:[0-9]*/\).*|\1|p' serve.out)
[ -n "$url" ] || { kill $pid; fail "no address printed"; }
curl -s -c jar -b jar "${url}login" > login.html
token=$(sed -n "s|.*name='csrf' value='\([0-9a-f]*\)'.*|\1|p" login.html)
[ -n "$token" ] || { kill $pid; fail "no login token"; }
curl -s -c jar -b jar -o /dev/null -w '%{http_code} %{redirect_url}\n' --data-urlencode "csrf=$token" \
  --data-urlencode user=halsted --data-urlencode 'password=another password' --data-urlencode next=/ "${url}login" > login.txt
grep -q "^303 ${url}\$" login.txt || { kill $pid; fail "login: $(cat login.txt)"; }
curl -s -b jar -o /dev/null -w '%{http_code} %{redirect_url}\n' "$url" | grep -q "^303 ${url}review\$" || { kill $pid; fail "landing"; }
curl -s -b jar "${url}review" | grep -q "Attempts to review" || { kill $pid; fail "review page"; }
curl -s -b jar "${url}attempts/1" > attempt.html
grep -q "<img src='/attempts/1/pictures/top.png'" attempt.html || { kill $pid; fail "attempt page"; }
# both instruments' tip paths on each of the four plots (from above, from the side; with the ports, the work area)
for hand in left right; do
  [ "$(grep -o "class='tool-path' data-instrument='$hand'" attempt.html | wc -l)" -eq 4 ] || { kill $pid; fail "tool paths: $hand"; }
done
# in the scene's frame: the left port (trocar) is left of the right one, 160 mm apart (the default mounts)
ports=$(grep -o "class='port' data-instrument='[a-z]*' cx='[-0-9.]*'" attempt.html | head -n 2 | sed "s/.*cx='//; s/'//" | tr '\n' ' ')
awk -v p="$ports" 'BEGIN { split(p, x, " "); exit !(x[1] < x[2]) }' || { kill $pid; fail "ports: $ports"; }
curl -s -b jar -o top.png -w '%{http_code} %{content_type}\n' "${url}attempts/1/pictures/top.png" > picture.txt
grep -q "^200 image/png$" picture.txt || { kill $pid; fail "picture: $(cat picture.txt) $(head -c 300 top.png)"; }
head -c 4 top.png | od -An -c | grep -q 'P   N   G' || { kill $pid; fail "not a PNG"; }
[ -f w.db.pictures/attempt-1-side.png ] || { kill $pid; fail "pictures not kept"; }
# the rescore form on the attempt page, posted with its CSRF token: the recording replayed under
# rubric 3, stored and audited with the instructor; the same again is refused (409)
grep -q "<form class='rescore' method='post' action='/attempts/1/rescore'>" attempt.html || { kill $pid; fail "no rescore form"; }
csrf=$(sed -n "s|.*name='csrf' value='\([0-9a-f]*\)'.*|\1|p" attempt.html | head -n 1)
curl -s -b jar -o /dev/null -w '%{http_code} %{redirect_url}\n' --data-urlencode "csrf=$csrf" "${url}attempts/1/rescore" > rescore.txt
grep -q "^303 ${url}attempts/1\$" rescore.txt || { kill $pid; fail "browser rescore: $(cat rescore.txt)"; }
sqlite3 w.db "SELECT group_concat(rubric_version) FROM attempt_scores WHERE attempt_id = 1;
              SELECT u.name FROM audit_log l JOIN users u ON u.id = l.user_id
              WHERE l.action = 'rescore' AND l.attempt_id = 1 AND l.detail LIKE 'from 127.0.0.1: rubric 2 -> 3, %'" > rescored.txt
[ "$(cat rescored.txt | tr '\n' ' ')" = "2,3 halsted " ] || { kill $pid; fail "browser rescore not stored and audited: $(cat rescored.txt)"; }
curl -s -b jar -o again.html -w '%{http_code}\n' --data-urlencode "csrf=$csrf" "${url}attempts/1/rescore" | grep -qx 409 \
  && grep -q "scored under rubric 3 already" again.html || { kill $pid; fail "second rescore: $(cat again.html)"; }
kill -TERM $pid
wait $pid || fail "serve exited $? on SIGTERM"
# sessions are in the database: after a restart the same cookie is still logged in
"$lapknot" serve --listen 127.0.0.1:0 --trusted-proxy 127.0.0.1 --db w.db > serve2.out 2>&1 &
pid=$!
for i in $(seq 50); do grep -q "^lapknot serve: http://" serve2.out && break; sleep 0.1; done
url=$(sed -n 's|^lapknot serve: \(http://127.0.0.1:[0-9]*/\).*|\1|p' serve2.out)
[ -n "$url" ] || { kill $pid; fail "no address printed after the restart"; }
curl -s -b jar "${url}review" | grep -q "Attempts to review" || { kill $pid; fail "the restart logged halsted out"; }
[ "$(sqlite3 w.db "SELECT count(*) FROM sessions")" = 1 ] || { kill $pid; fail "sessions"; }
kill -TERM $pid
wait $pid || fail "serve exited $? on SIGTERM after the restart"
set +e
"$lapknot" serve --trusted-proxy localhost --db w.db 2> err.txt; code=$?
set -e
[ $code -eq 2 ] && grep -q -- "--trusted-proxy: expects IPv4 or IPv6 addresses" err.txt || fail "--trusted-proxy localhost: $code $(cat err.txt)"
sqlite3 w.db "SELECT action FROM audit_log ORDER BY id" | tr '\n' ' ' | grep -q "user_add user_add review rescore login rescore" || fail "audit"
echo ok
