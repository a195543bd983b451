// The operator API (docs/operator.md): JSON in and out, every refusal an ApiError with the
// server's own one-line message.

const TOKEN_KEY = "missionctl-token";

// A server bound beyond loopback needs a bearer token: open the page as .../#token=TOKEN once;
// it is kept for the tab (sessionStorage) and taken out of the address bar.
(function takeToken() {
  const m = location.hash.match(/token=([^&]+)/);
  if (m) {
    sessionStorage.setItem(TOKEN_KEY, decodeURIComponent(m[1]));
    history.replaceState(null, "", location.pathname + location.search);
  }
})();

export function token() {
  return sessionStorage.getItem(TOKEN_KEY);
}

export class ApiError extends Error {
  constructor(status, detail, body) {
    super(detail);
    this.status = status;
    this.body = body ?? {};
    this.nearestFree = this.body.nearest_free_m ?? null;
  }
}

export async function api(method, path, body) {
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const t = token();
  if (t) headers.Authorization = `Bearer ${t}`;
  let response;
  try {
    response = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch {
    throw new ApiError(0, "no answer from the server: is missionctl serve still running?");
  }
  let data = null;
  try {
    data = await response.json();
  } catch {
    data = null;
  }
  if (!response.ok) {
    const detail = data && typeof data.detail === "string" ? data.detail : `${response.status} ${response.statusText}`;
    throw new ApiError(response.status, detail, data);
  }
  return data;
}

export function streamUrl(since) {
  const params = new URLSearchParams({ live: "true", since: String(since) });
  const t = token();
  if (t) params.set("access_token", t); // EventSource sends no headers
  return `/api/events/stream?${params}`;
}
