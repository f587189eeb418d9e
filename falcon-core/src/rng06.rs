//! An adapter from a `rand_core` 0.6 generator to the `rand_core` 0.10 [`Rng`] the agents take
//! (feature `rand_core_06`).
//!
//! Many HALs' hardware generators (and older PRNG crates) implement `rand_core` 0.6's
//! `RngCore`; the agents take a generator of `rand_core` 0.10. [`Rng06`] wraps the older one,
//! by value or by `&mut`:
//!
//! ```
//! use falcon_core::rng06::Rng06;
//! use falcon_core::{ActionSet, Params, TdFalcon};
//!
//! // Stands for a HAL's generator that implements rand_core 0.6.
//! struct HalRng(u32);
//! impl rand_core_06::RngCore for HalRng {
//!     fn next_u32(&mut self) -> u32 {
//!         self.0 = self.0.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
//!         self.0
//!     }
//!     fn next_u64(&mut self) -> u64 {
//!         rand_core_06::impls::next_u64_via_u32(self)
//!     }
//!     fn fill_bytes(&mut self, dest: &mut [u8]) {
//!         rand_core_06::impls::fill_bytes_via_next(self, dest)
//!     }
//!     fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand_core_06::Error> {
//!         self.fill_bytes(dest);
//!         Ok(())
//!     }
//! }
//!
//! let mut hal_rng = HalRng(7);
//! let mut agent = TdFalcon::<f32, 2, 2, 8>::new(&Params::delayed_reward().check().unwrap());
//! let mut rng = Rng06(&mut hal_rng); // borrows the HAL's generator
//! let action = agent.act(&[0.5, 0.5], ActionSet::all(2), &mut rng).unwrap();
//! assert!(action < 2);
//! ```
//!
//! A `rand_core` 0.6 generator cannot fail through `next_u32` and `next_u64`, the only draws the
//! agents make, so the adapter is infallible ([`Rng`]). Do not implement the 0.10 traits for a
//! `&mut` of your own generator by hand: `rand_core` 0.10 already implements them for every
//! `DerefMut` of a generator, and the two implementations conflict.

use core::convert::Infallible;

use rand_core::TryRng;

/// A `rand_core` 0.6 generator as a `rand_core` 0.10 [`rand_core::Rng`]: each draw is the
/// wrapped generator's draw of the same width.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng06<R>(pub R);

impl<R: rand_core_06::RngCore> TryRng for Rng06<R> {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(self.0.next_u32())
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.0.next_u64())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        self.0.fill_bytes(dst);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use rand_core::Rng as _;

    use super::*;

    /// A 0.6 generator that counts, with distinct widths: each draw passes through unchanged.
    struct Counter(u64);

    impl rand_core_06::RngCore for Counter {
        fn next_u32(&mut self) -> u32 {
            self.0 += 1;
            self.0 as u32
        }
        fn next_u64(&mut self) -> u64 {
            self.0 += 1;
            self.0 << 32
        }
        fn fill_bytes(&mut self, dest: &mut [u8]) {
            dest.fill(self.0 as u8);
        }
        fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand_core_06::Error> {
            self.fill_bytes(dest);
            Ok(())
        }
    }

    #[test]
    fn every_draw_is_the_wrapped_generators() {
        let mut inner = Counter(0);
        let mut rng = Rng06(&mut inner);
        assert_eq!(rng.next_u32(), 1);
        assert_eq!(rng.next_u64(), 2 << 32);
        let mut buf = [0u8; 3];
        rng.fill_bytes(&mut buf);
        assert_eq!(buf, [2; 3]);
        assert_eq!(inner.0, 2, "the borrowed generator advanced");
    }
}
