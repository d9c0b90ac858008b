// Small DOM helpers.
export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attributes: Record<string, string> = {},
  ...children: (Node | string)[]
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attributes)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

export function formatBytes(n: number): string {
  if (n < 1024) return `${n} B`;
  if (n < 1024 ** 2) return `${(n / 1024).toFixed(1)} KiB`;
  if (n < 1024 ** 3) return `${(n / 1024 ** 2).toFixed(1)} MiB`;
  return `${(n / 1024 ** 3).toFixed(2)} GiB`;
}

export function ms(seconds: number): string {
  return `${(seconds * 1000).toFixed(1)} ms`;
}

// A REST error body ({"error": {"code", "message"}}) as one line.
export async function errorText(response: Response): Promise<string> {
  try {
    const body = await response.json();
    if (body?.error?.message) return `${response.status} ${body.error.code}: ${body.error.message}`;
  } catch {
    // not JSON
  }
  return `${response.status} ${response.statusText}`;
}

// fetch() a JSON endpoint; throws an Error whose message is the server's error line.
export async function api<T = unknown>(method: string, path: string, body?: unknown): Promise<T> {
  const response = await fetch(path, {
    method,
    credentials: "same-origin",
    headers: body === undefined ? {} : { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (!response.ok) throw new Error(await errorText(response));
  const text = await response.text();
  return (text ? JSON.parse(text) : {}) as T;
}
