/// <reference types="vitest/config" />
// Build: one small first-page bundle; Plotly is imported lazily (src/plots/Plot.tsx) and so
// lands in a chunk of its own that loads only on a page with a plot.
import react from "@vitejs/plugin-react";
import { defineConfig } from "vite";

export default defineConfig({
  plugins: [react()],
  base: "/",
  build: { outDir: "dist", assetsDir: "assets", chunkSizeWarningLimit: 5000 },
  server: { proxy: { "^/(studies|schedules|keys|health|ready|openapi.json)": "http://127.0.0.1:8000" } },
  test: {
    environment: "jsdom",
    globals: true,
    setupFiles: ["tests/setup.ts"],
    globalSetup: ["tests/api-server.ts"],
    include: ["tests/**/*.test.{ts,tsx}"],
    testTimeout: 20000,
    hookTimeout: 60000,
  },
});
