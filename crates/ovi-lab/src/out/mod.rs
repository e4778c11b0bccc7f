//! What every experiment writes: atomic files ([`io`]), the summary schema and its
//! statistics ([`stats`]), PNG + SVG line plots with an embedded font ([`plot`]).

pub mod io;
pub mod plot;
pub mod stats;
