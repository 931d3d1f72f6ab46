//! Traverses (issue 25): the stations of a gallery placed relative to each
//! other, so their models join into one. So far: the registration of one
//! station onto its neighbour ([`register`]): point-to-plane ICP over the
//! overlapping surface, with the directions the geometry cannot fix (the
//! axis of a straight, featureless tunnel) detected from the problem's
//! conditioning and held at the initial guess.

pub mod register;
