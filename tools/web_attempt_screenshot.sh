#!/bin/sh
# Makes docs/web/attempt-real.png: the attempt page of a real single-throw tie (its pictures and tool
# paths), as an instructor sees it in `lapknot serve`. After a build, from the repository:
#   sh tools/web_attempt_screenshot.sh
# A throwaway database and server on 127.0.0.1:18125; the login goes through a static page served on
# 127.0.0.1:18126 (the same site) that sets the login form's cookie and submits the form, as the
# page tests do (tests/web/test_pages.cpp).
set -eu
repo=$(pwd)
L=$repo/build/apps/lapknot/lapknot
D=$repo/data
W=$(mktemp -d)
trap 'kill $spid $hpid 2>/dev/null; rm -rf "$W"' EXIT
cd "$W"
$L trainee add --name "Noa Novice" --cohort 2026 --db s.db > /dev/null
echo 'instructor password' | $L user add --name halsted --role instructor --instructor "Dr. Halsted" --cohorts 2026 --db s.db > /dev/null
$L train --trainee 1 --curriculum $D/curricula/instrument-ties.json --exercise tie-single-throw \
  --left scripted:$D/trajectories/tie-single-left.json --right scripted:$D/trajectories/tie-single-right.json --db s.db > /dev/null
$L serve --listen 127.0.0.1:18125 --db s.db > serve.out 2>&1 &
spid=$!
cat > go.html <<'HTML'
<!DOCTYPE html><html><body><form method="post" action="http://127.0.0.1:18125/login">
<input name="csrf" value="0123456789abcdef"><input name="user" value="halsted">
<input name="password" value="instructor password"><input name="next" value="/attempts/1"></form>
<script>document.cookie = "lapknot_login=0123456789abcdef; path=/; SameSite=Strict"; document.forms[0].submit();</script>
</body></html>
HTML
python3 -m http.server 18126 --bind 127.0.0.1 > http.out 2>&1 &
hpid=$!
sleep 1.5
HOME=$W chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=$W/profile --virtual-time-budget=20000 \
  --hide-scrollbars --window-size=1100,1900 --screenshot=$repo/docs/web/attempt-real.png http://127.0.0.1:18126/go.html 2> /dev/null
echo "wrote docs/web/attempt-real.png"
