//! One test per criterion kind, with exact numbers.
