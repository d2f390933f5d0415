// The supervisor's public HTTP API and its event stream, as the console
// uses them. The bearer token lives in sessionStorage: it is kept for this
// browser tab's session only and sent on every request once given.

const TOKEN_KEY = "strata.token";

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) {
    sessionStorage.setItem(TOKEN_KEY, value);
  } else {
    sessionStorage.removeItem(TOKEN_KEY);
  }
}

function headers(extra) {
  const h = { ...extra };
  const t = token();
  if (t) {
    h.Authorization = `Bearer ${t}`;
  }
  return h;
}

// An error answer of the API: its problem+json body (RFC 9457).
export class Problem extends Error {
  constructor(status, body) {
    super(body.detail || body.title || `HTTP ${status}`);
    this.status = status;
    this.title = body.title || `HTTP ${status}`;
    this.detail = body.detail || "";
    this.code = body.code || null;
    this.path = body.path ?? null;
  }
}

// `method path` with an optional JSON body; the parsed answer, or a thrown
// Problem (a network failure becomes one with status 0).
export async function request(method, path, body) {
  let response;
  try {
    response = await fetch(path, {
      method,
      headers: headers(body === undefined ? {} : { "content-type": "application/json" }),
      body: body === undefined ? undefined : body,
    });
  } catch (e) {
    throw new Problem(0, { title: "No answer", detail: `the supervisor could not be reached (${e.message})` });
  }
  const text = await response.text();
  let parsed = null;
  if (text) {
    try {
      parsed = JSON.parse(text);
    } catch {
      parsed = { detail: text };
    }
  }
  if (!response.ok) {
    throw new Problem(response.status, parsed || {});
  }
  return parsed;
}

// Reads a Server-Sent Events stream with fetch (so that the token goes in
// a header, which an EventSource cannot send) and resumes after a lost
// connection with `Last-Event-ID`, as an EventSource would, until
// `signal` (an AbortSignal, optional) aborts. `onEvent(type, data, id)`
// gets each event, `onStatus(text, ok)` each change of the connection;
// `label` starts each status text.
export function follow(path, label, onEvent, onStatus, signal) {
  let last = null;
  let retry = 500;
  async function once() {
    const h = headers({ accept: "text/event-stream" });
    if (last !== null) {
      h["Last-Event-ID"] = last;
    }
    const response = await fetch(path, { headers: h, signal });
    if (!response.ok) {
      throw new Error(`HTTP ${response.status}`);
    }
    const resumed = last === null ? "" : ` (resumed after ${last})`;
    onStatus(`${label}: live${resumed}`, true);
    retry = 500;
    const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) {
        return;
      }
      buffer += value;
      let end;
      while ((end = buffer.indexOf("\n\n")) >= 0) {
        const block = buffer.slice(0, end);
        buffer = buffer.slice(end + 2);
        const message = { id: null, type: "message", data: [], comment: null };
        for (const line of block.split("\n")) {
          const colon = line.indexOf(":");
          const field = colon < 0 ? line : line.slice(0, colon);
          const raw = colon < 0 ? "" : line.slice(colon + 1);
          const v = raw.startsWith(" ") ? raw.slice(1) : raw;
          if (field === "") {
            message.comment = v;
          } else if (field === "id") {
            message.id = v;
          } else if (field === "event") {
            message.type = v;
          } else if (field === "data") {
            message.data.push(v);
          }
        }
        if (message.id !== null) {
          last = message.id;
        }
        if (message.comment && message.comment.startsWith("lagged")) {
          onEvent("lagged", { detail: message.comment }, null);
        }
        if (message.data.length) {
          onEvent(message.type, JSON.parse(message.data.join("\n")), message.id);
        }
      }
    }
  }
  async function loop() {
    while (!(signal && signal.aborted)) {
      try {
        await once();
        onStatus(`${label}: connection closed, reconnecting`, false);
      } catch (e) {
        if (signal && signal.aborted) {
          return;
        }
        onStatus(`${label}: connection lost (${e.message}), retrying in ${retry / 1000} s`, false);
      }
      await new Promise((r) => setTimeout(r, retry));
      retry = Math.min(retry * 2, 8000);
    }
  }
  loop();
}

// `GET /v1/events`, every event as it comes ([`follow`]).
export function followEvents(onEvent, onStatus) {
  follow("/v1/events", "events", onEvent, onStatus);
}
