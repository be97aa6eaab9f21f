// Point colours for each colour mode: the camera's RGB, the class colour of the fused or
// CRF label, or the confidence as a heat map.

export type ColorMode = 'rgb' | 'label' | 'crf' | 'confidence';
export const COLOR_MODES: ColorMode[] = ['rgb', 'label', 'crf', 'confidence'];

/** 0xRRGGBB as [r, g, b] in 0..255. */
export function unpackRgb(rgb: number): [number, number, number] {
  return [(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255];
}

/**
 * A heat map from blue (0) through green to red (1), as in most viewers' confidence views;
 * `c` is a confidence byte (0..255).
 */
export function heat(c: number): [number, number, number] {
  const t = Math.min(Math.max(c / 255, 0), 1);
  const r = Math.round(255 * Math.min(Math.max(1.5 - Math.abs(4 * t - 3), 0), 1));
  const g = Math.round(255 * Math.min(Math.max(1.5 - Math.abs(4 * t - 2), 0), 1));
  const b = Math.round(255 * Math.min(Math.max(1.5 - Math.abs(4 * t - 1), 0), 1));
  return [r, g, b];
}

/** Fills `out` (RGB bytes per point) for `mode`. Labels outside the palette are grey. */
export function fillColors(
  out: Uint8Array,
  mode: ColorMode,
  chunk: { rgb: Uint8Array; labels: Uint8Array[]; confidences: Uint8Array[] },
  palette: [number, number, number][],
): void {
  const n = out.length / 3;
  if (mode === 'rgb') {
    out.set(chunk.rgb.subarray(0, 3 * n));
    return;
  }
  const layer = mode === 'crf' ? 1 : 0;
  for (let i = 0; i < n; ++i) {
    const c =
      mode === 'confidence'
        ? heat(chunk.confidences[layer][i])
        : (palette[chunk.labels[layer][i]] ?? [128, 128, 128]);
    out[3 * i] = c[0];
    out[3 * i + 1] = c[1];
    out[3 * i + 2] = c[2];
  }
}
