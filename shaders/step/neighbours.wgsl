// The neighbour spans of the passes that visit the 3 × 3 cells around a
// point (prefixed after common.wgsl to those that bind `cells`): cells are
// numbered row by row and their particles are contiguous, so the three
// cells of a row are one span of slots, or two where a periodic x axis wraps.

// The slots of the cells of row `c.y + oy` from `c.x − 1` to `c.x + 1`:
// `[x, y)` and `[z, w)` (the second empty unless the row wraps), empty
// outside a non-periodic grid. `base` selects the fluid cell starts (0) or
// the walls' (`P.wall_cells`).
fn row_spans(c: vec2i, oy: i32, base: u32) -> vec4u {
    var y = c.y + oy;
    let ny = i32(P.ny);
    if PERIODIC_Y {
        y = (y + ny) % ny;
    } else if y < 0 || y >= ny {
        return vec4u(0u);
    }
    let nx = i32(P.nx);
    let row = base + u32(y) * P.nx;
    let lo = c.x - 1;
    let hi = c.x + 1;
    if PERIODIC_X && lo < 0 {
        // Cells nx − 1, then 0 and 1.
        return vec4u(cells[row + u32(nx - 1)], cells[row + u32(nx)], cells[row], cells[row + u32(hi) + 1u]);
    }
    if PERIODIC_X && hi >= nx {
        // Cells lo and nx − 1, then 0.
        return vec4u(cells[row + u32(lo)], cells[row + u32(nx)], cells[row], cells[row + 1u]);
    }
    let a = u32(max(lo, 0));
    let b = u32(min(hi, nx - 1));
    return vec4u(cells[row + a], cells[row + b + 1u], 0u, 0u);
}
