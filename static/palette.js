// The one palette of the plots (the explorer's, the monitor's, the 3D view's time cursor).

export const PALETTE = {
  spindle: "#2b5d8a", roller: "#e07b39", exact: "#1c2733", linear: "#2a9d8f", fast: "#c8553d",
  parts: ["#7aa6c2", "#9b5de5", "#2a9d8f"], grid: "#e7ecf1", zeroline: "#9aa7b4", ink: "#1c2733",
  faint: "#b8c4d0", marker: "#ff3b30", stick: "#d00000", warning: "#b3261e", note: "#8a4a1c",
  band: "rgba(224,123,57,0.16)", estimateBand: "rgba(224,123,57,0.22)",
  conditioningFill: "rgba(155,93,229,0.22)", patternFill: "rgba(42,157,143,0.25)",
  // the monitor's event kinds
  frictionStep: "#c8553d", conditionerFault: "#9b5de5", stiEndpoint: "#2a9d8f",
  cursor: "#c8553d",
};

export const FONT_FAMILY = "system-ui, -apple-system, Segoe UI, Roboto, Arial, sans-serif";

// The plots' type size [px]: 0.9 of the root's, which media queries (the viewport's width) and
// presenter mode (the root's class) set. It is read again only after a resize or a change of the
// root's class or style: reading it while the page holds changes not yet laid out forces a layout
// (about 3 ms a slider step at 1920 x 1080).
let resizes = 0;
window.addEventListener("resize", () => { resizes += 1; });
let rootSize = 0, rootKey = "";

// The root's font size [px].
export function rootFontSize() {
  const root = document.documentElement;
  const key = `${resizes}|${root.className}|${root.getAttribute("style")}`;
  if (key !== rootKey) {
    rootKey = key;
    rootSize = parseFloat(getComputedStyle(root).fontSize) || 14;
  }
  return rootSize;
}

export const plotFontSize = () => Math.round(rootFontSize() * 0.9);
