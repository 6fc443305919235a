//! A large sample for the benches and the ports' tests.

use iceoryx2::prelude::ZeroCopySend;
use pico_ipc_types::{Header, Invalid, Validate};
use zerocopy::FromZeros;

/// `N` bytes after a header: a large sample (a map, a grid, an image).
#[derive(Clone, Copy, FromZeros)]
#[repr(C)]
pub struct Blob<const N: usize> {
    pub header: Header,
    pub used: u64,
    pub bytes: [u8; N],
}

// SAFETY: `Blob` is `repr(C)` plain data with no pointers, the same in
// every process.
unsafe impl<const N: usize> ZeroCopySend for Blob<N> {}

impl<const N: usize> std::fmt::Debug for Blob<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Blob<{N}> {{ used: {} }}", self.used)
    }
}

impl<const N: usize> Validate for Blob<N> {
    fn validate(&self) -> Result<(), Invalid> {
        if self.used as usize <= N {
            Ok(())
        } else {
            Err(Invalid::CountOverCapacity("used"))
        }
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.header
    }
}
