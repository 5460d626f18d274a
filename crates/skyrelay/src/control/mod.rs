//! Controllers: the mobile sensors' adaptive potential field (Sec. 4.1,
//! eqs. 7-14, Algorithm 1) and the mobile router's potential controller
//! (eqs. 24-26, SPEC section 5).

pub mod router;
pub mod sensor;
