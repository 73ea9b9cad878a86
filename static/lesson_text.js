// Quantities in a lesson's text, shown in the units on screen.
//
// A lesson file writes a quantity as {{value unit}} ("{{0.70 m/s}}", "{{3 psi}}") or, to follow one
// parameter's unit, {{value unit|group.key}}. The page writes it in the unit the explorer shows that
// kind of quantity in: under SI the quantity's SI unit; under the engineering units the unit as
// written when the page shows some parameter in it (ft/min, rpm, psi, nm), else the unit of the
// parameter named, or of the first parameter of that SI unit (m/s -> the pad speed's ft/min).

import { fmt } from "./format.js";
import { unitLabel } from "./units.js";

export const QUANTITY_TAG = /\{\{\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)\s+([^|}\s]+)\s*(?:\|\s*([\w.]+)\s*)?\}\}/g;

// A converted number: four significant digits, never rounding away a digit of its integer part.
export function quantityNumber(x) {
  const a = Math.abs(x);
  const whole = a >= 1 ? Math.floor(Math.log10(a)) + 1 : 0;
  return fmt(x, Math.min(Math.max(4, whole), 6));
}

// The unit a quantity written in `unit` (optionally following parameter `path`) is shown in.
export function displayUnitFor(unit, path, { state, units }) {
  const table = units.table;
  const quantity = table[unit]?.quantity;
  if (!quantity) return unit;
  const si = Object.keys(table).find((u) => table[u].quantity === quantity && table[u].factor === 1) ?? unit;
  if (state.units === "si") return si;
  const specs = [...state.specs.values()];
  if (path && state.specs.has(path)) return state.unitOf(path);
  if (specs.some((s) => s.display_unit === unit)) return unit;
  const spec = specs.find((s) => s.unit === si);
  return spec ? state.unitOf(spec.path) : unit;
}

// `text` with each {{value unit}} written in the units on screen.
export function lessonText(text, { state, units }) {
  return String(text ?? "").replace(QUANTITY_TAG, (_, value, unit, path) => {
    const target = displayUnitFor(unit, path, { state, units });
    let x = Number(value);
    try { x = units.toDisplay(units.toSI(x, unit), target); } catch (_err) { return `${value} ${unit}`; }
    return `${quantityNumber(x)} ${unitLabel(target)}`.trim();
  });
}
