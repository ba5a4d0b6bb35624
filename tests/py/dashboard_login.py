"""Drives Debian's Chromium over the DevTools protocol (--remote-debugging-pipe, stdlib only)
through the dashboard's token prompt.

Usage: dashboard_login.py CHROMIUM URL TOKEN SESSION_ID
Loads URL, waits for the token form, checks no session row is shown before it, enters TOKEN,
waits for the row of SESSION_ID, and prints one JSON line with what it saw.
"""
import fcntl
import json
import os
import subprocess
import sys
import tempfile
import time

WAIT_S = 30


class Browser:
    def __init__(self, chromium, profile):
        cmd_r, self.cmd_w = os.pipe()
        self.res_r, res_w = os.pipe()

        def fds():
            # Chromium reads commands on fd 3 and writes replies on fd 4. Copies above 10
            # first, so moving one into place cannot clobber the other; close_fds stays off
            # (it runs after this hook and would close 3 and 4 again).
            a = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(res_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", "--remote-debugging-pipe",
             "about:blank"],
            preexec_fn=fds, close_fds=False,
            stdout=subprocess.DEVNULL, stderr=open(os.path.join(profile, "stderr.log"), "wb"))
        self.profile = profile
        os.close(cmd_r)
        os.close(res_w)
        self.buf = b""
        self.next_id = 0
        self.session = None

    def call(self, method, params=None, session=True):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self.cmd_w, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self.buf:
                chunk = os.read(self.res_r, 65536)
                if not chunk:
                    with open(os.path.join(self.profile, "stderr.log"), "rb") as f:
                        tail = f.read()[-3000:].decode(errors="replace")
                    raise SystemExit(f"chromium closed the pipe during {method}:\n{tail}")
                self.buf += chunk
            raw, self.buf = self.buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise SystemExit(f"{method}: {reply['error']}")
                return reply["result"]

    def eval(self, js):
        r = self.call("Runtime.evaluate", {"expression": js, "returnByValue": True})
        return r["result"].get("value")

    def wait(self, js):
        end = time.time() + WAIT_S
        while time.time() < end:
            if self.eval(js):
                return True
            time.sleep(0.2)
        return False


def main():
    chromium, url, token, sid = sys.argv[1:5]
    with tempfile.TemporaryDirectory() as profile:
        b = Browser(chromium, profile)
        try:
            target = b.call("Target.createTarget", {"url": url}, session=False)["targetId"]
            b.session = b.call("Target.attachToTarget",
                               {"targetId": target, "flatten": True}, session=False)["sessionId"]
            seen = {}
            seen["login_shown"] = b.wait(
                "(() => { const f = document.getElementById('login'); return f && !f.hidden; })()")
            row = f"document.querySelector('#sessions tbody tr[data-id=\"{sid}\"]') !== null"
            seen["row_before_token"] = b.eval(row)
            b.eval("document.getElementById('token-input').value = %s;"
                   "document.getElementById('login').requestSubmit();" % json.dumps(token))
            seen["row_after_token"] = b.wait(row)
            seen["login_hidden_after"] = b.eval("document.getElementById('login').hidden")
            seen["detail_id"] = b.eval("document.getElementById('detail-id').textContent")
            seen["token_in_url"] = token in b.eval("location.href")
            seen["kept_for_tab"] = b.eval("sessionStorage.getItem('groundstation.token')") == token
            print(json.dumps(seen))
        finally:
            try:
                b.call("Browser.close", session=False)
            except SystemExit:
                pass
            b.proc.wait(timeout=10)


if __name__ == "__main__":
    main()
