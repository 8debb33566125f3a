// The 3-D surface turned and zoomed without a mouse: the camera's geometry, and the view
// buttons of a Plot with cameraControls, by click and by key, each moving Plotly's camera
// from where it is (a drag's camera included) through Plotly.relayout. plotly.js draws no
// WebGL in jsdom: a stand-in keeps the camera as Plotly keeps it (in the graph div's
// _fullLayout); the real one is turned by keys in the browser run (e2e/run.mjs).
import { fireEvent, render, screen, within } from "@testing-library/react";
import userEvent from "@testing-library/user-event";
import { describe, expect, it, vi } from "vitest";
import { type Camera, DEFAULT_CAMERA, cameraOf, describeCamera, rotate, spherical, zoom } from "../src/model/camera";
import { Plot } from "../src/plots/Plot";

type Gd = HTMLElement & { _fullLayout?: { scene?: { camera?: Camera } } };
const calls = vi.hoisted(() => ({ relayout: [] as Record<string, unknown>[], react: [] as Record<string, unknown>[] }));
vi.mock("plotly.js-dist-min", () => ({
  default: {
    react: (gd: Gd, _data: unknown, layout: { scene?: { camera?: Camera } }) => {
      calls.react.push(layout);
      gd._fullLayout = { scene: { camera: layout.scene?.camera ?? gd._fullLayout?.scene?.camera ?? structuredClone(DEFAULT_CAMERA) } };
    },
    relayout: (gd: Gd, update: Record<string, unknown>) => {
      calls.relayout.push(update);
      gd._fullLayout!.scene!.camera = update["scene.camera"] as Camera;
      return Promise.resolve(gd);
    },
    purge: () => {},
  },
}));

const close = (a: number, b: number, tol = 1e-9) => expect(Math.abs(a - b)).toBeLessThan(tol);

describe("the camera's geometry", () => {
  it("turns about the vertical and tilts at the same distance, zooms along the view", () => {
    const s0 = spherical(DEFAULT_CAMERA);
    close(s0.r, Math.sqrt(3 * 1.25 ** 2));
    close(s0.azimuth, 45);
    const right = spherical(rotate(DEFAULT_CAMERA, 15, 0));
    close(right.azimuth, 60);
    close(right.elevation, s0.elevation);
    close(right.r, s0.r);
    const up = spherical(rotate(DEFAULT_CAMERA, 0, 15));
    close(up.elevation, s0.elevation + 15);
    close(up.azimuth, 45);
    // never over the top: the elevation stops at 85 degrees
    close(spherical(rotate(DEFAULT_CAMERA, 0, 200)).elevation, 85);
    const z = zoom(DEFAULT_CAMERA, 0.8);
    close(spherical(z).r, 0.8 * s0.r);
    close(z.eye.x / z.eye.z, 1); // same direction
    // a turned-away centre: the eye moves about the centre, not the origin
    const off: Camera = { eye: { x: 2, y: 1, z: 1 }, center: { x: 1, y: 1, z: 1 }, up: { x: 0, y: 0, z: 1 } };
    const half = rotate(off, 180, 0);
    close(half.eye.x, 0);
    close(half.eye.y, 1);
    expect(half.center).toEqual(off.center);
    expect(cameraOf({ eye: { x: 1 } })).toEqual({ ...DEFAULT_CAMERA, eye: { x: 1, y: 1.25, z: 1.25 } });
    expect(describeCamera(DEFAULT_CAMERA)).toBe("azimuth 45°, elevation 35°, distance 2.17");
  });
});

describe("the view buttons of a 3-D plot", () => {
  const data = [{ type: "surface", z: [[1, 2], [3, 4]] }];
  const layout = { scene: { xaxis: { title: { text: "x" } } } };

  it("are buttons with names, reached by Tab, each moving Plotly's camera one step", async () => {
    calls.relayout.length = 0;
    const user = userEvent.setup();
    const { container } = render(<Plot label="y over a and b" data={data} layout={layout} cameraControls />);
    const gd = container.querySelector("figure > div") as Gd;
    await vi.waitFor(() => expect(gd._fullLayout?.scene?.camera).toBeDefined());
    const group = screen.getByRole("group", { name: "View of y over a and b" });
    const names = within(group).getAllByRole("button").map((b) => b.getAttribute("aria-label"));
    expect(names).toEqual(["Turn left", "Turn right", "Tilt up", "Tilt down", "Zoom in", "Zoom out", "Reset view"]);
    expect(group).toHaveAccessibleDescription("On these buttons: arrow keys turn, + and − zoom, Home resets.");
    // a drag left the camera somewhere else: the keys go on from there
    gd._fullLayout!.scene!.camera = rotate(DEFAULT_CAMERA, -30, 10);
    const dragged = spherical(gd._fullLayout!.scene!.camera);
    await user.tab();
    expect(within(group).getByRole("button", { name: "Turn left" })).toHaveFocus();
    await user.tab();
    expect(within(group).getByRole("button", { name: "Turn right" })).toHaveFocus();
    await user.keyboard("{Enter}");
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(1));
    const turned = spherical(gd._fullLayout!.scene!.camera!);
    close(turned.azimuth, dragged.azimuth + 15);
    close(turned.r, dragged.r);
    await vi.waitFor(() => expect(within(group).getByRole("status")).toHaveTextContent(`View: ${describeCamera(gd._fullLayout!.scene!.camera!)}`));
    // the arrow keys and + on a focused button
    await user.keyboard("{ArrowUp}");
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(2));
    close(spherical(gd._fullLayout!.scene!.camera!).elevation, turned.elevation + 15);
    await user.keyboard("+");
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(3));
    close(spherical(gd._fullLayout!.scene!.camera!).r, 0.8 * turned.r);
    await user.keyboard("{ArrowLeft}{ArrowLeft}");
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(5));
    close(spherical(gd._fullLayout!.scene!.camera!).azimuth, dragged.azimuth - 15);
    // a key that is not the view's does nothing
    fireEvent.keyDown(within(group).getByRole("button", { name: "Turn right" }), { key: "x" });
    await user.keyboard("{Home}");
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(6));
    expect(gd._fullLayout!.scene!.camera).toEqual(DEFAULT_CAMERA);
    await user.click(within(group).getByRole("button", { name: "Zoom out" }));
    await vi.waitFor(() => expect(calls.relayout).toHaveLength(7));
    close(spherical(gd._fullLayout!.scene!.camera!).r, spherical(DEFAULT_CAMERA).r / 0.8);
  });

  it("keep the camera when the figure is drawn again (a slider moved)", async () => {
    calls.react.length = 0;
    const { container, rerender } = render(<Plot label="y" data={data} layout={layout} cameraControls />);
    const gd = container.querySelector("figure > div") as Gd;
    await vi.waitFor(() => expect(calls.react).toHaveLength(1));
    fireEvent.click(screen.getByRole("button", { name: "Turn right" }));
    await vi.waitFor(() => expect(spherical(gd._fullLayout!.scene!.camera!).azimuth).toBeCloseTo(60, 9));
    const turned = gd._fullLayout!.scene!.camera!;
    rerender(<Plot label="y" data={[{ ...data[0] }]} layout={{ scene: { ...layout.scene } }} cameraControls />);
    await vi.waitFor(() => expect(calls.react).toHaveLength(2));
    expect(calls.react[1].scene).toMatchObject({ camera: turned });
    // a figure that sets its own camera gets it
    const own = rotate(DEFAULT_CAMERA, 90, 0);
    rerender(<Plot label="y" data={[{ ...data[0] }]} layout={{ scene: { ...layout.scene, camera: own } }} cameraControls />);
    await vi.waitFor(() => expect(calls.react).toHaveLength(3));
    expect(gd._fullLayout!.scene!.camera).toEqual(own);
  });
});
