//! Plane-to-plane homography by the normalised direct linear transform (Hartley & Zisserman,
//! alg. 4.2): both point sets are translated to their centroid and scaled to a mean distance of √2,
//! the 2n × 9 system is solved in the least-squares sense by SVD, and the result is denormalised.

use nalgebra::{DMatrix, Matrix3, Vector3};

/// A 3×3 homography, row-major.
pub type Homography = [f64; 9];

/// Applies `m` to the homogeneous point `p`.
pub fn apply(m: &Homography, p: [f64; 3]) -> [f64; 3] {
    [
        m[0] * p[0] + m[1] * p[1] + m[2] * p[2],
        m[3] * p[0] + m[4] * p[1] + m[5] * p[2],
        m[6] * p[0] + m[7] * p[1] + m[8] * p[2],
    ]
}

/// Applies `m` to the inhomogeneous point `p`; `None` where the result is at infinity.
pub fn apply_point(m: &Homography, p: [f64; 2]) -> Option<[f64; 2]> {
    let w = apply(m, [p[0], p[1], 1.0]);
    (w[2].abs() > 1e-12).then(|| [w[0] / w[2], w[1] / w[2]])
}

fn normaliser(pts: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let d = pts
        .iter()
        .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    if d.is_nan() || d <= 1e-12 || !d.is_finite() {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / d;
    Some(Matrix3::new(
        s,
        0.0,
        -s * cx,
        0.0,
        s,
        -s * cy,
        0.0,
        0.0,
        1.0,
    ))
}

/// Fits `dst ≈ M · src` (homogeneous) over ≥ 4 correspondences by normalised DLT. The result has
/// unit Frobenius norm and the sign that puts `src` points at positive homogeneous scale
/// (`(M·[x, y, 1])₂ > 0` on average). Errors: fewer than 4 points, non-finite values, all points
/// (nearly) coincident or collinear.
pub fn fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Result<Homography, String> {
    if src.len() != dst.len() {
        return Err(format!(
            "{} source but {} target points",
            src.len(),
            dst.len()
        ));
    }
    if src.len() < 4 {
        return Err(format!(
            "{} correspondences: expected at least 4",
            src.len()
        ));
    }
    if src
        .iter()
        .chain(dst)
        .any(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err("a correspondence is not finite".into());
    }
    let ts = normaliser(src).ok_or("source points coincide")?;
    let td = normaliser(dst).ok_or("target points coincide")?;
    let n = src.len();
    let mut a = DMatrix::<f64>::zeros(2 * n.max(5), 9);
    for (i, (s, d)) in src.iter().zip(dst).enumerate() {
        let p = ts * Vector3::new(s[0], s[1], 1.0);
        let q = td * Vector3::new(d[0], d[1], 1.0);
        let (x, y) = (p[0], p[1]);
        let (u, v) = (q[0], q[1]);
        let r0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for k in 0..9 {
            a[(2 * i, k)] = r0[k];
            a[(2 * i + 1, k)] = r1[k];
        }
    }
    let svd = a.svd(false, true);
    let vt = svd.v_t.ok_or("SVD failed")?;
    let (k_min, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .ok_or("SVD failed")?;
    // Degenerate configurations leave more than one (near-)zero singular value.
    let mut sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    sv.sort_by(|a, b| a.total_cmp(b));
    if sv[1] <= 1e-9 * sv[8].max(1e-300) {
        return Err("points are degenerate (collinear or too few distinct)".into());
    }
    let h = vt.row(k_min);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let td_inv = td.try_inverse().ok_or("normalisation not invertible")?;
    let mut m = td_inv * hn * ts;
    let norm = m.norm();
    if norm.is_nan() || norm <= 0.0 || !norm.is_finite() {
        return Err("degenerate homography".into());
    }
    m /= norm;
    let w: f64 = src
        .iter()
        .map(|s| (m * Vector3::new(s[0], s[1], 1.0))[2].signum())
        .sum();
    if w < 0.0 {
        m = -m;
    }
    Ok([
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 0)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 0)],
        m[(2, 1)],
        m[(2, 2)],
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_homography_from_exact_points() {
        let m_true = [1.2, 0.1, 30.0, -0.05, 0.9, 12.0, 0.001, 0.0005, 1.0];
        let src: Vec<[f64; 2]> = (0..12)
            .map(|i| [(i % 4) as f64 * 37.0 - 50.0, (i / 4) as f64 * 21.0 + 3.0])
            .collect();
        let dst: Vec<[f64; 2]> = src
            .iter()
            .map(|p| apply_point(&m_true, *p).unwrap())
            .collect();
        let m = fit(&src, &dst).unwrap();
        for (s, d) in src.iter().zip(&dst) {
            let q = apply_point(&m, *s).unwrap();
            assert!((q[0] - d[0]).abs() < 1e-6 && (q[1] - d[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn too_few_or_collinear_points_are_errors() {
        let src = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(fit(&src, &src).unwrap_err().contains("at least 4"));
        let line: Vec<[f64; 2]> = (0..8).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(fit(&line, &line).is_err());
    }
}
