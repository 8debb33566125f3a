// The 3-D surface's camera moved by keys and buttons (a mouse drag is not the only way to
// turn it). Plotly's scene camera is an eye point looking at a centre, z up; turning it is
// moving the eye on a sphere about the centre: azimuth about the z axis, elevation above the
// x-y plane, and zooming is changing the sphere's radius.

export interface Vec3 {
  x: number;
  y: number;
  z: number;
}

export interface Camera {
  eye: Vec3;
  center: Vec3;
  up: Vec3;
}

/** Plotly's default scene camera. */
export const DEFAULT_CAMERA: Camera = { eye: { x: 1.25, y: 1.25, z: 1.25 }, center: { x: 0, y: 0, z: 0 }, up: { x: 0, y: 0, z: 1 } };

/** One key press or button press: 15 degrees of turn, a fifth closer or farther. */
export const STEP_DEG = 15;
export const ZOOM = 0.8;
/** Below 85 degrees the view never passes over the top (where "up" would flip). */
const MAX_ELEVATION = (85 * Math.PI) / 180;
const RADIUS = [0.3, 12] as const;

export interface Spherical {
  /** distance from the centre */
  r: number;
  /** degrees about z from the x axis */
  azimuth: number;
  /** degrees above the x-y plane */
  elevation: number;
}

export function spherical(c: Camera): Spherical {
  const dx = c.eye.x - c.center.x;
  const dy = c.eye.y - c.center.y;
  const dz = c.eye.z - c.center.z;
  const r = Math.hypot(dx, dy, dz);
  return { r, azimuth: (Math.atan2(dy, dx) * 180) / Math.PI, elevation: r ? (Math.asin(dz / r) * 180) / Math.PI : 0 };
}

function fromSpherical(c: Camera, s: Spherical): Camera {
  const az = (s.azimuth * Math.PI) / 180;
  const el = Math.max(-MAX_ELEVATION, Math.min(MAX_ELEVATION, (s.elevation * Math.PI) / 180));
  const r = Math.max(RADIUS[0], Math.min(RADIUS[1], s.r));
  return {
    eye: { x: c.center.x + r * Math.cos(el) * Math.cos(az), y: c.center.y + r * Math.cos(el) * Math.sin(az), z: c.center.z + r * Math.sin(el) },
    center: { ...c.center },
    up: { x: 0, y: 0, z: 1 },
  };
}

/** The camera turned by `dAzimuth` degrees about the vertical and tilted by `dElevation`
 * (the elevation kept within ±85°), at the same distance. */
export function rotate(c: Camera, dAzimuth: number, dElevation: number): Camera {
  const s = spherical(c);
  return fromSpherical(c, { ...s, azimuth: s.azimuth + dAzimuth, elevation: s.elevation + dElevation });
}

/** The camera `factor` times as far from the centre (below 1: closer), same direction. */
export function zoom(c: Camera, factor: number): Camera {
  const s = spherical(c);
  return fromSpherical(c, { ...s, r: s.r * factor });
}

/** A camera as Plotly holds it (any of its parts may be missing): the default's in their place. */
export function cameraOf(raw: unknown): Camera {
  const c = (raw ?? {}) as Partial<Record<keyof Camera, Partial<Vec3>>>;
  const vec = (v: Partial<Vec3> | undefined, d: Vec3): Vec3 => ({
    x: Number.isFinite(v?.x) ? (v!.x as number) : d.x,
    y: Number.isFinite(v?.y) ? (v!.y as number) : d.y,
    z: Number.isFinite(v?.z) ? (v!.z as number) : d.z,
  });
  return { eye: vec(c.eye, DEFAULT_CAMERA.eye), center: vec(c.center, DEFAULT_CAMERA.center), up: vec(c.up, DEFAULT_CAMERA.up) };
}

/** What the camera shows, in words (for a screen reader's live region). */
export function describeCamera(c: Camera): string {
  const s = spherical(c);
  const deg = (v: number) => `${Math.round(((v % 360) + 540) % 360 - 180)}°`;
  return `azimuth ${deg(s.azimuth)}, elevation ${Math.round(s.elevation)}°, distance ${s.r.toFixed(2)}`;
}
