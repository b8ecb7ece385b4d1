// The service API as the page sees it: the job, its artifacts, with or without an API key.
//
// The key comes from the URL fragment (#key=tpk_...; a fragment never reaches a server log)
// or from the login prompt, and is kept in sessionStorage for this tab only. Without a key
// the requests go out anonymously, which a server in local mode accepts.

const STORAGE = "thermoplan.apiKey";

export class AuthRequired extends Error {
  constructor(status, detail) {
    super(detail || `HTTP ${status}`);
    this.status = status;
  }
}

export function keyFromFragment(hash) {
  const params = new URLSearchParams((hash || "").replace(/^#/, ""));
  const key = params.get("key");
  return key && key.trim() ? key.trim() : null;
}

export function storedKey() {
  try {
    return window.sessionStorage.getItem(STORAGE);
  } catch {
    return null;
  }
}

export function storeKey(key) {
  try {
    if (key) window.sessionStorage.setItem(STORAGE, key);
    else window.sessionStorage.removeItem(STORAGE);
  } catch {
    // storage disabled: the key lives only as long as the page
  }
}

export class Api {
  constructor(base, key) {
    this.base = base.replace(/\/$/, "");
    this.key = key;
  }

  headers() {
    return this.key ? { Authorization: `Bearer ${this.key}` } : {};
  }

  async get(path) {
    const res = await fetch(this.base + path, { headers: this.headers() });
    if (res.status === 401 || res.status === 403) {
      let detail = "";
      try {
        detail = (await res.json()).detail || "";
      } catch {
        detail = res.statusText;
      }
      throw new AuthRequired(res.status, detail);
    }
    if (!res.ok) {
      let detail = res.statusText;
      try {
        detail = (await res.json()).detail || detail;
      } catch {
        // not a problem document
      }
      throw new Error(`${path}: HTTP ${res.status} ${detail}`);
    }
    return res;
  }

  async job(id) {
    return (await this.get(`/v1/jobs/${encodeURIComponent(id)}`)).json();
  }

  async artifacts(id) {
    const body = await (await this.get(`/v1/jobs/${encodeURIComponent(id)}/artifacts`)).json();
    return body.artifacts;
  }

  async artifactBytes(id, name) {
    const path = `/v1/jobs/${encodeURIComponent(id)}/artifacts/${encodeURIComponent(name)}`;
    return (await this.get(path)).arrayBuffer();
  }

  async artifactJson(id, name) {
    return JSON.parse(new TextDecoder().decode(await this.artifactBytes(id, name)));
  }
}
