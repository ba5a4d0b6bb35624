// groundstation dashboard pages: the operator's token and authenticated fetches (shared by the
// sessions page and the SAR map).
"use strict";
// The operator's token (`groundstation token create --role operator`), asked for once and kept
// for this tab only (sessionStorage); sent as a header, never in a URL.
const TOKEN_KEY = "groundstation.token";
const token = () => sessionStorage.getItem(TOKEN_KEY);
function authFetch(p, opts = {}) {
  const headers = new Headers(opts.headers || {});
  const t = token();
  if (t) headers.set("Authorization", `Bearer ${t}`);
  return fetch(p, { ...opts, headers }).then((r) => {
    if (r.status === 401) showLogin(token() ? "That token was refused (unknown or revoked)." : "");
    if (r.status === 403) showLogin("This token may not read the operator API (an operator or admin token is needed).");
    return r;
  });
}
const api = (p) => authFetch(p).then((r) => (r.ok ? r.json() : Promise.reject(r.status)));
// Images and downloads need the header too: fetched as blobs, shown through object URLs.
const blobUrls = new Map();
async function blobUrl(p, slot) {
  const r = await authFetch(p);
  if (!r.ok) throw r.status;
  const u = URL.createObjectURL(await r.blob());
  if (blobUrls.has(slot)) URL.revokeObjectURL(blobUrls.get(slot));
  blobUrls.set(slot, u);
  return u;
}
function showLogin(why) {
  const f = document.getElementById("login");
  f.hidden = false;
  document.getElementById("login-why").textContent = why || "This server wants a token.";
}
// Each page defines onToken() (called once a token was entered) before this file's handlers run.
document.getElementById("login").onsubmit = (e) => {
  e.preventDefault();
  const v = document.getElementById("token-input").value.trim();
  if (!v) return;
  sessionStorage.setItem(TOKEN_KEY, v);
  document.getElementById("token-input").value = "";
  document.getElementById("login").hidden = true;
  if (typeof onToken === "function") onToken();
};
document.getElementById("logout").onclick = (e) => { e.preventDefault(); sessionStorage.removeItem(TOKEN_KEY); location.reload(); };
function el(tag, text) { const e = document.createElement(tag); if (text !== undefined) e.textContent = text; return e; }
// Server-Sent Events through fetch (EventSource cannot send the token header): calls
// onEvent(kind, data text) per message until the stream ends or `signal` aborts.
async function readEvents(path, signal, onEvent) {
  const r = await authFetch(path, { signal, headers: { Accept: "text/event-stream" } });
  if (!r.ok || !r.body) throw r.status;
  const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
  let buf = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buf += value;
    let end;
    while ((end = buf.indexOf("\n\n")) >= 0) {
      const block = buf.slice(0, end); buf = buf.slice(end + 2);
      let kind = "message"; const data = [];
      for (const line of block.split("\n")) {
        if (line.startsWith("event:")) kind = line.slice(6).trim();
        else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
      }
      if (data.length) onEvent(kind, data.join("\n"));
    }
  }
}
