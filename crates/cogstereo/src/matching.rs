//! Forward and inverse template matching (section 10, Eq. 20-21).
