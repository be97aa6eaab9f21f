// The session API (docs/architecture.md §10) as the viewer uses it: list, status, upload with progress.

export interface SessionSummary {
  id: string;
  name: string;
  state: string;
  frames_read: number;
  frames_total: number;
  keyframes: number;
  points: number;
  fps: Record<string, number>;
  warnings: string[];
  error: string;
  files: Record<string, string>;
}

/** The token the page was opened with (?token=...), passed on to every API call. */
export function token(): string | null {
  return new URLSearchParams(window.location.search).get('token');
}

export function withToken(url: string): string {
  const t = token();
  if (!t) return url;
  return url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(t);
}

async function json<T>(response: Response): Promise<T> {
  const body = await response.json().catch(() => null);
  if (!response.ok) throw new Error(body?.error?.message ?? `HTTP ${response.status}`);
  return body as T;
}

export async function listSessions(): Promise<SessionSummary[]> {
  return (await json<{ sessions: SessionSummary[] }>(await fetch(withToken('/api/v1/sessions')))).sessions;
}

export async function sessionStatus(id: string): Promise<SessionSummary> {
  return json<SessionSummary>(await fetch(withToken(`/api/v1/sessions/${encodeURIComponent(id)}`)));
}

export interface ModelSummary {
  name: string;
  usable: boolean;
  class_set?: string;
  format?: string;
  input?: string;
  error?: string;
}

export async function listModels(): Promise<{ default: string; models: ModelSummary[] }> {
  return json(await fetch(withToken('/api/v1/models')));
}

export interface UploadParameters {
  name: string;
  calibration?: string;
  classes?: string;
  model?: string;
}

/** The query string of an upload (empty values left out). */
export function uploadQuery(p: UploadParameters): string {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(p)) if (v) q.set(k, v);
  return q.toString();
}

/** POSTs the file as the raw body (the server streams it to disk); `progress` in 0..1. */
export function uploadVideo(
  file: File,
  parameters: UploadParameters,
  progress: (fraction: number) => void,
): Promise<SessionSummary> {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('POST', withToken('/api/v1/sessions?' + uploadQuery(parameters)));
    xhr.setRequestHeader('Content-Type', file.type.startsWith('video/') ? file.type : 'application/octet-stream');
    xhr.upload.onprogress = (e) => e.lengthComputable && progress(e.loaded / e.total);
    xhr.onload = () => {
      let body: { error?: { message?: string } } & Partial<SessionSummary> = {};
      try {
        body = JSON.parse(xhr.responseText);
      } catch {
        /* not JSON: reported below */
      }
      if (xhr.status === 201) resolve(body as SessionSummary);
      else reject(new Error(body.error?.message ?? `upload failed: HTTP ${xhr.status}`));
    };
    xhr.onerror = () => reject(new Error('upload failed: the connection broke'));
    xhr.send(file);
  });
}
