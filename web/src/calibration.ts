// The upload form's calibration: a preset name, or intrinsics typed in, as the server's
// `calibration` parameter (a preset name or calib.json text).

export interface CalibrationForm {
  preset: string; // '' (none: the server assumes a 60-degree field of view), 'manual', or a preset
  width?: number;
  height?: number;
  fx?: number;
  fy?: number;
  cx?: number;
  cy?: number;
}

/** The parameter, or undefined for none; throws with a message for incomplete intrinsics. */
export function calibrationParameter(f: CalibrationForm): string | undefined {
  if (f.preset === '') return undefined;
  if (f.preset !== 'manual') return f.preset;
  const fields = ['width', 'height', 'fx', 'fy', 'cx', 'cy'] as const;
  for (const k of fields) {
    const v = f[k];
    if (v === undefined || !Number.isFinite(v) || v <= 0) throw new Error(`calibration: ${k} must be a positive number`);
  }
  return JSON.stringify({
    width: Math.round(f.width!),
    height: Math.round(f.height!),
    fx: f.fx,
    fy: f.fy,
    cx: f.cx,
    cy: f.cy,
    distortion: [0, 0, 0, 0, 0],
  });
}
