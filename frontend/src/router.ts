// Routing in the URL's fragment (#/studies/3): the API serves the page at / and owns every
// other path, so the dashboard's pages never collide with API routes.
import { useEffect, useState } from "react";

export type Route =
  | { page: "studies" }
  | { page: "new"; from?: number }
  | { page: "study"; id: number; tab: string }
  | { page: "schedules" }
  | { page: "keys" };

export function parseRoute(hash: string): Route {
  const parts = hash.replace(/^#\/?/, "").split("?")[0].split("/").filter(Boolean);
  if (parts[0] === "new") {
    const from = Number(new URLSearchParams(hash.split("?")[1] ?? "").get("from"));
    return Number.isInteger(from) && from > 0 ? { page: "new", from } : { page: "new" };
  }
  if (parts[0] === "schedules") return { page: "schedules" };
  if (parts[0] === "keys") return { page: "keys" };
  if (parts[0] === "studies" && parts[1] && /^\d+$/.test(parts[1])) {
    return { page: "study", id: Number(parts[1]), tab: parts[2] ?? "runs" };
  }
  return { page: "studies" };
}

export function href(route: Route): string {
  switch (route.page) {
    case "studies":
      return "#/studies";
    case "new":
      return route.from ? `#/new?from=${route.from}` : "#/new";
    case "study":
      return `#/studies/${route.id}/${route.tab}`;
    case "schedules":
      return "#/schedules";
    case "keys":
      return "#/keys";
  }
}

export function navigate(route: Route): void {
  window.location.hash = href(route);
}

export function useRoute(): Route {
  const [route, setRoute] = useState(() => parseRoute(window.location.hash));
  useEffect(() => {
    const on = () => setRoute(parseRoute(window.location.hash));
    window.addEventListener("hashchange", on);
    return () => window.removeEventListener("hashchange", on);
  }, []);
  return route;
}
