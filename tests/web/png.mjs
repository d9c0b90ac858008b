// A small PNG reader for the browser test's pixel checks (8-bit RGB/RGBA, non-interlaced: what
// Chromium's screenshots are). Returns { width, height, channels, pixels }.
import { inflateSync } from "node:zlib";

export function decodePng(buffer) {
  const signature = "89504e470d0a1a0a";
  if (buffer.subarray(0, 8).toString("hex") !== signature) throw new Error("not a PNG");
  let width = 0, height = 0, colourType = 0;
  const idat = [];
  for (let at = 8; at < buffer.length;) {
    const length = buffer.readUInt32BE(at);
    const type = buffer.toString("latin1", at + 4, at + 8);
    const data = buffer.subarray(at + 8, at + 8 + length);
    if (type === "IHDR") {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error("only 8-bit non-interlaced PNGs");
      colourType = data[9];
    } else if (type === "IDAT") {
      idat.push(data);
    }
    at += 12 + length;
  }
  const channels = colourType === 6 ? 4 : colourType === 2 ? 3 : 0;
  if (!channels) throw new Error(`PNG colour type ${colourType} not handled`);
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const pixels = Buffer.alloc(stride * height);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const out = pixels.subarray(y * stride, (y + 1) * stride);
    const up = y ? pixels.subarray((y - 1) * stride, y * stride) : Buffer.alloc(stride);
    for (let i = 0; i < stride; ++i) {
      const a = i >= channels ? out[i - channels] : 0, b = up[i], c = i >= channels ? up[i - channels] : 0;
      let v = line[i];
      if (filter === 1) v += a;
      else if (filter === 2) v += b;
      else if (filter === 3) v += (a + b) >> 1;
      else if (filter === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      out[i] = v & 0xff;
    }
  }
  return { width, height, channels, pixels };
}

// Distinct colours (quantised to 4 bits per channel) and the fraction of pixels that differ from
// the most common colour (the clear colour of an empty canvas).
export function describe(image) {
  const counts = new Map();
  const n = image.width * image.height;
  for (let i = 0; i < n; ++i) {
    const o = i * image.channels;
    const key = ((image.pixels[o] >> 4) << 8) | ((image.pixels[o + 1] >> 4) << 4) | (image.pixels[o + 2] >> 4);
    counts.set(key, (counts.get(key) ?? 0) + 1);
  }
  const top = Math.max(...counts.values());
  return { colours: counts.size, nonBackground: 1 - top / n };
}

// Fraction of pixels whose colour changed by more than `threshold` in any channel.
export function difference(a, b, threshold = 24) {
  if (a.width !== b.width || a.height !== b.height) return 1;
  let changed = 0;
  const n = a.width * a.height;
  for (let i = 0; i < n; ++i) {
    const o = i * a.channels, p = i * b.channels;
    if (Math.abs(a.pixels[o] - b.pixels[p]) > threshold || Math.abs(a.pixels[o + 1] - b.pixels[p + 1]) > threshold ||
        Math.abs(a.pixels[o + 2] - b.pixels[p + 2]) > threshold) changed++;
  }
  return changed / n;
}
