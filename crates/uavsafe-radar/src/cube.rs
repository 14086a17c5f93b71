//! The ADC data cube of one radar frame: complex IF samples per chirp loop, virtual antenna and sample.

use num_complex::Complex32;

use crate::error::RadarError;
use crate::params::RadarParams;

/// One frame of complex ADC samples, laid out `[chirp][antenna][sample]` (row-major).
///
/// `chirps` counts chirp loops (one chirp per TX each, = the Doppler FFT length); `antennas` are the
/// virtual antennas `m = tx · num_rx + rx`; `samples` are the complex ADC samples of one chirp.
#[derive(Debug, Clone, PartialEq)]
pub struct AdcCube {
    /// Chirp loops (chirps per TX).
    pub chirps: usize,
    /// Virtual antennas.
    pub antennas: usize,
    /// Complex samples per chirp.
    pub samples: usize,
    /// `chirps · antennas · samples` samples, `[chirp][antenna][sample]`.
    pub data: Vec<Complex32>,
}

impl AdcCube {
    /// An all-zero cube of the given shape.
    pub fn zeros(chirps: usize, antennas: usize, samples: usize) -> Self {
        Self {
            chirps,
            antennas,
            samples,
            data: vec![Complex32::new(0.0, 0.0); chirps * antennas * samples],
        }
    }

    /// An all-zero cube shaped for `params`.
    pub fn for_params(params: &RadarParams) -> Self {
        Self::zeros(
            params.chirps_per_tx,
            params.virtual_antennas(),
            params.samples_per_chirp,
        )
    }

    /// A cube from its parts, checking that `data` has `chirps · antennas · samples` elements.
    pub fn new(
        chirps: usize,
        antennas: usize,
        samples: usize,
        data: Vec<Complex32>,
    ) -> Result<Self, RadarError> {
        let cube = Self {
            chirps,
            antennas,
            samples,
            data,
        };
        cube.check()?;
        Ok(cube)
    }

    /// Checks that `data.len()` matches the shape.
    pub fn check(&self) -> Result<(), RadarError> {
        let n = self
            .chirps
            .checked_mul(self.antennas)
            .and_then(|x| x.checked_mul(self.samples));
        if n != Some(self.data.len()) {
            return Err(RadarError::CubeShape {
                what: format!(
                    "{} chirps × {} antennas × {} samples, but data holds {} samples",
                    self.chirps,
                    self.antennas,
                    self.samples,
                    self.data.len()
                ),
            });
        }
        Ok(())
    }

    /// Checks that the cube has the shape `params` describes.
    pub fn check_against(&self, params: &RadarParams) -> Result<(), RadarError> {
        self.check()?;
        let want = (
            params.chirps_per_tx,
            params.virtual_antennas(),
            params.samples_per_chirp,
        );
        if (self.chirps, self.antennas, self.samples) != want {
            return Err(RadarError::CubeShape {
                what: format!(
                    "cube is {}×{}×{} (chirps×antennas×samples), radar parameters say {}×{}×{}",
                    self.chirps, self.antennas, self.samples, want.0, want.1, want.2
                ),
            });
        }
        Ok(())
    }

    /// Index of sample `n` of antenna `m` in chirp `q`.
    #[inline]
    pub fn index(&self, q: usize, m: usize, n: usize) -> usize {
        (q * self.antennas + m) * self.samples + n
    }

    /// Sample `n` of antenna `m` in chirp `q`.
    #[inline]
    pub fn at(&self, q: usize, m: usize, n: usize) -> Complex32 {
        self.data[self.index(q, m, n)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_rejects_wrong_length() {
        let err = AdcCube::new(2, 2, 2, vec![Complex32::new(0.0, 0.0); 7]).unwrap_err();
        assert!(err.to_string().contains("data holds 7"), "{err}");
        assert!(AdcCube::new(2, 2, 2, vec![Complex32::new(0.0, 0.0); 8]).is_ok());
    }

    #[test]
    fn check_against_params() {
        let p = RadarParams::awr1443_paper();
        assert!(AdcCube::for_params(&p).check_against(&p).is_ok());
        assert!(AdcCube::zeros(64, 4, 64).check_against(&p).is_err());
    }

    #[test]
    fn index_is_chirp_antenna_sample_row_major() {
        let c = AdcCube::zeros(3, 4, 5);
        assert_eq!(c.index(0, 0, 1), 1);
        assert_eq!(c.index(0, 1, 0), 5);
        assert_eq!(c.index(1, 0, 0), 20);
    }
}
