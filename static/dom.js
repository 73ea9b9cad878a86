// Writing to the page only where something changes: a property set to the value it already has
// (a text, `hidden`, `title`, a control's value) still restyles its element, and an update cycle
// that rewrote every one of them laid out the page anew at each slider step.

// Set `node[key]` to `value` unless it holds that value already.
export function update(node, key, value) {
  if (node[key] !== value) node[key] = value;
}
