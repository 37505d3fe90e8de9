//! Reports: figures as data (`figures`), rendered to SVG and PNG (`plot`),
//! and the self-contained HTML page (`html`).

pub mod figures;
pub mod html;
pub mod plot;
