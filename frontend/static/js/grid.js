// The one grid renderer: an SVG of a width x height grid of cells, with cells drawn in place,
// grid lines and paths through cell centres. The participant's picture of the table
// (participant_grid.js) and the console's pictures of NSE labels (console_participant.js) are
// both drawn with it. Cells are [column, row], 0-based from the top-left.

import { svg } from "./dom.js";

export class Grid {
  // ``size``: a cell's side in SVG units; ``pad``: room around the cells (arrows, strokes).
  constructor(width, height, { size = 48, pad = 0 } = {}) {
    this.width = width;
    this.height = height;
    this.size = size;
    this.pad = pad;
  }

  get viewBox() {
    const { width, height, size, pad } = this;
    return `0 0 ${width * size + 2 * pad} ${height * size + 2 * pad}`;
  }

  // Top-left corner and centre of a cell.
  corner([x, y]) {
    return [this.pad + x * this.size, this.pad + y * this.size];
  }

  centre(cell) {
    const [x, y] = this.corner(cell);
    return [x + this.size / 2, y + this.size / 2];
  }

  // A rect over ``cell``, ``inset`` units inside its border.
  cellRect(cell, attrs = {}, inset = 0, ...children) {
    const [x, y] = this.corner(cell);
    return svg("rect", { x: x + inset, y: y + inset, width: this.size - 2 * inset,
      height: this.size - 2 * inset, ...attrs }, ...children);
  }

  // A rect under the whole grid.
  background(attrs = {}) {
    return svg("rect", { x: this.pad, y: this.pad, width: this.width * this.size,
      height: this.height * this.size, ...attrs });
  }

  // The lines between the cells and around the grid.
  lines(attrs = { class: "gridline" }) {
    const { width, height, size, pad } = this;
    const lines = [];
    for (let x = 0; x <= width; x++) {
      lines.push(svg("line", { ...attrs, x1: pad + x * size, y1: pad, x2: pad + x * size,
        y2: pad + height * size }));
    }
    for (let y = 0; y <= height; y++) {
      lines.push(svg("line", { ...attrs, x1: pad, y1: pad + y * size, x2: pad + width * size,
        y2: pad + y * size }));
    }
    return lines;
  }

  // A line through the centres of ``cells``.
  path(cells, attrs = {}) {
    const points = cells.map((cell) => this.centre(cell).join(",")).join(" ");
    return svg("polyline", { points, ...attrs });
  }

  // Text in the middle of ``cell`` (``dy`` below its centre).
  label(cell, text, attrs = {}, dy = 4) {
    const [cx, cy] = this.centre(cell);
    return svg("text", { x: cx, y: cy + dy, "text-anchor": "middle", ...attrs }, text);
  }

  // The <svg> element of the picture.
  picture(attrs = {}, ...children) {
    return svg("svg", { viewBox: this.viewBox, ...attrs }, ...children);
  }
}
