//! `artreg._core.se3_*`: SE(3) and SO(3) on numpy arrays, one item or a batch.
//!
//! Every function takes one item (`(6,)` tangent, `(4, 4)` pose, `(3,)` point, ...) or a
//! batch `(N, ...)`; binary functions broadcast one item against a batch. Batches are
//! computed with the GIL released.

use artreg_core::lie::LieGroup;
use artreg_core::{se3, Error, SE3, SO3};
use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::{batch_len, broadcast, f64_array, item, value_error};

/// How one item of an argument is read and checked.
type Reader<const K: usize, T> = fn([f64; K], &'static str) -> Result<T, Error>;

fn finite<const K: usize>(x: &[f64; K], arg: &'static str) -> Result<(), Error> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { arg })
    }
}

fn read_tangent(x: [f64; 6], arg: &'static str) -> Result<Vector6<f64>, Error> {
    finite(&x, arg)?;
    Ok(Vector6::from_column_slice(&x))
}

fn read_pose(x: [f64; 16], arg: &'static str) -> Result<SE3, Error> {
    SE3::from_matrix(&Matrix4::from_row_slice(&x), arg)
}

fn read_point(x: [f64; 3], arg: &'static str) -> Result<Vector3<f64>, Error> {
    finite(&x, arg)?;
    Ok(Vector3::from_column_slice(&x))
}

fn read_rotation(x: [f64; 9], arg: &'static str) -> Result<SO3, Error> {
    SO3::from_matrix(Matrix3::from_row_slice(&x), arg)
}

fn read_quaternion(x: [f64; 4], arg: &'static str) -> Result<SO3, Error> {
    SO3::from_quaternion(x, arg)
}

/// Row-major flattening of a nalgebra matrix (nalgebra stores column-major).
fn rows<const R: usize, const C: usize, const N: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
) -> [f64; N] {
    let mut out = [0.0; N];
    for (k, o) in out.iter_mut().enumerate() {
        *o = m[(k / C, k % C)];
    }
    out
}

fn pose_out(t: &SE3) -> [f64; 16] {
    rows::<4, 4, 16>(&t.to_matrix())
}

fn mat6_out(m: &Matrix6<f64>) -> [f64; 36] {
    rows::<6, 6, 36>(m)
}

fn tangent_out(v: &Vector6<f64>) -> [f64; 6] {
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

fn into_numpy<'py>(
    py: Python<'py>,
    batch: Option<usize>,
    shape: &[usize],
    data: Vec<f64>,
) -> Bound<'py, PyArrayDyn<f64>> {
    let full: Vec<usize> = batch.into_iter().chain(shape.iter().copied()).collect();
    ArrayD::from_shape_vec(IxDyn(&full), data)
        .expect("output length matches its shape by construction")
        .into_pyarray(py)
}

/// A finite input whose result is not finite: values so large that the maths overflows
/// float64 (e.g. `|w| ~ 1e300`), or a singular point (`|w| = 2 pi` for the inverse Jacobians).
fn overflow(args: &str, batch: Option<usize>, i: usize) -> PyErr {
    let at = match batch {
        Some(_) => format!(" (item {i} of the batch)"),
        None => String::new(),
    };
    PyValueError::new_err(format!(
        "{args}: the result is not finite{at}: values too large for float64, or a singular \
         point such as |w| = 2 pi for the inverse Jacobians"
    ))
}

/// Appends `r` to `out`, or says which input made it non-finite.
fn push_finite<const M: usize>(
    out: &mut Vec<f64>,
    r: [f64; M],
    args: &str,
    batch: Option<usize>,
    i: usize,
) -> PyResult<()> {
    if r.iter().all(|v| v.is_finite()) {
        out.extend_from_slice(&r);
        Ok(())
    } else {
        Err(overflow(args, batch, i))
    }
}

/// Apply `f` to each item of one argument.
fn map1<'py, const K: usize, A, const M: usize>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    arg: &'static str,
    item_shape: &[usize],
    out_shape: &[usize],
    read: Reader<K, A>,
    f: fn(&A) -> [f64; M],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let array = f64_array(obj, arg)?;
    let view = array.as_array();
    let batch = batch_len(&view, item_shape, arg)?;
    let run = || -> PyResult<Vec<f64>> {
        let n = batch.unwrap_or(1);
        let mut out = Vec::with_capacity(n * M);
        for i in 0..n {
            let a = read(item::<K>(&view, batch, i), arg).map_err(|e| value_error(e, batch, i))?;
            push_finite(&mut out, f(&a), arg, batch, i)?;
        }
        Ok(out)
    };
    let data = if batch.is_some() {
        py.detach(run)?
    } else {
        run()?
    };
    Ok(into_numpy(py, batch, out_shape, data))
}

/// Apply `f` to pairs of items of two arguments, broadcasting a single item against a batch.
#[allow(clippy::type_complexity)]
fn map2<'py, const K: usize, A, const L: usize, B, const M: usize>(
    py: Python<'py>,
    (a_obj, a_arg, a_shape, read_a): (&Bound<'py, PyAny>, &'static str, &[usize], Reader<K, A>),
    (b_obj, b_arg, b_shape, read_b): (&Bound<'py, PyAny>, &'static str, &[usize], Reader<L, B>),
    out_shape: &[usize],
    f: fn(&A, &B) -> [f64; M],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a_array = f64_array(a_obj, a_arg)?;
    let b_array = f64_array(b_obj, b_arg)?;
    let (a_view, b_view) = (a_array.as_array(), b_array.as_array());
    let a_batch = batch_len(&a_view, a_shape, a_arg)?;
    let b_batch = batch_len(&b_view, b_shape, b_arg)?;
    let batch = broadcast(a_batch, a_arg, b_batch, b_arg)?;
    let both = format!("{a_arg}, {b_arg}");
    let run = || -> PyResult<Vec<f64>> {
        let n = batch.unwrap_or(1);
        // A single item is read (and checked) once, then reused for the whole batch.
        let a_single = match a_batch {
            None => Some(
                read_a(item::<K>(&a_view, None, 0), a_arg).map_err(|e| value_error(e, None, 0))?,
            ),
            Some(_) => None,
        };
        let b_single = match b_batch {
            None => Some(
                read_b(item::<L>(&b_view, None, 0), b_arg).map_err(|e| value_error(e, None, 0))?,
            ),
            Some(_) => None,
        };
        let mut out = Vec::with_capacity(n * M);
        for i in 0..n {
            let a_item;
            let a = match &a_single {
                Some(a) => a,
                None => {
                    a_item = read_a(item::<K>(&a_view, a_batch, i), a_arg)
                        .map_err(|e| value_error(e, a_batch, i))?;
                    &a_item
                }
            };
            let b_item;
            let b = match &b_single {
                Some(b) => b,
                None => {
                    b_item = read_b(item::<L>(&b_view, b_batch, i), b_arg)
                        .map_err(|e| value_error(e, b_batch, i))?;
                    &b_item
                }
            };
            push_finite(&mut out, f(a, b), &both, batch, i)?;
        }
        Ok(out)
    };
    let data = if batch.is_some() {
        py.detach(run)?
    } else {
        run()?
    };
    Ok(into_numpy(py, batch, out_shape, data))
}

const TANGENT: &[usize] = &[6];
const POSE: &[usize] = &[4, 4];
const POINT: &[usize] = &[3];
const MAT6: &[usize] = &[6, 6];
const MAT3: &[usize] = &[3, 3];
const QUAT: &[usize] = &[4];

/// Exp: (6,) -> (4, 4), (N, 6) -> (N, 4, 4).
#[pyfunction]
fn se3_exp<'py>(py: Python<'py>, xi: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, xi, "xi", TANGENT, POSE, read_tangent, |x| {
        pose_out(&SE3::exp(x))
    })
}

/// Log: (4, 4) -> (6,), (N, 4, 4) -> (N, 6).
#[pyfunction]
#[pyo3(name = "se3_log")]
fn se3_log_py<'py>(
    py: Python<'py>,
    T: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, T, "T", POSE, TANGENT, read_pose, |t| {
        tangent_out(&t.log())
    })
}

/// Inverse: (4, 4) -> (4, 4), batched.
#[pyfunction]
fn se3_inverse<'py>(
    py: Python<'py>,
    T: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, T, "T", POSE, POSE, read_pose, |t| {
        pose_out(&t.inverse())
    })
}

/// Adjoint: (4, 4) -> (6, 6), batched.
#[pyfunction]
fn se3_adjoint<'py>(
    py: Python<'py>,
    T: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, T, "T", POSE, MAT6, read_pose, |t| {
        mat6_out(&t.adjoint())
    })
}

/// Left Jacobian: (6,) -> (6, 6), batched.
#[pyfunction]
fn se3_left_jacobian<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, xi, "xi", TANGENT, MAT6, read_tangent, |x| {
        mat6_out(&se3::left_jacobian(x))
    })
}

/// Right Jacobian: (6,) -> (6, 6), batched.
#[pyfunction]
fn se3_right_jacobian<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, xi, "xi", TANGENT, MAT6, read_tangent, |x| {
        mat6_out(&se3::right_jacobian(x))
    })
}

/// Inverse of the left Jacobian: (6,) -> (6, 6), batched.
#[pyfunction]
fn se3_left_jacobian_inverse<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, xi, "xi", TANGENT, MAT6, read_tangent, |x| {
        mat6_out(&se3::left_jacobian_inverse(x))
    })
}

/// Inverse of the right Jacobian: (6,) -> (6, 6), batched.
#[pyfunction]
fn se3_right_jacobian_inverse<'py>(
    py: Python<'py>,
    xi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, xi, "xi", TANGENT, MAT6, read_tangent, |x| {
        mat6_out(&se3::right_jacobian_inverse(x))
    })
}

/// Compose: T1 T2, broadcast.
#[pyfunction]
fn se3_compose<'py>(
    py: Python<'py>,
    T1: &Bound<'py, PyAny>,
    T2: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map2(
        py,
        (T1, "T1", POSE, read_pose),
        (T2, "T2", POSE, read_pose),
        POSE,
        |a, b| pose_out(&a.compose(b)),
    )
}

/// Right plus: T Exp(xi), broadcast.
#[pyfunction]
fn se3_plus<'py>(
    py: Python<'py>,
    T: &Bound<'py, PyAny>,
    xi: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map2(
        py,
        (T, "T", POSE, read_pose),
        (xi, "xi", TANGENT, read_tangent),
        POSE,
        |t, x| pose_out(&t.plus(x)),
    )
}

/// Right minus: Log(T2^-1 T1), broadcast.
#[pyfunction]
fn se3_minus<'py>(
    py: Python<'py>,
    T1: &Bound<'py, PyAny>,
    T2: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map2(
        py,
        (T1, "T1", POSE, read_pose),
        (T2, "T2", POSE, read_pose),
        TANGENT,
        |a, b| tangent_out(&a.minus(b)),
    )
}

/// Transform points: T p, broadcast (one pose and many points, many poses and one point, or pairwise).
#[pyfunction]
fn se3_transform_points<'py>(
    py: Python<'py>,
    T: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map2(
        py,
        (T, "T", POSE, read_pose),
        (points, "points", POINT, read_point),
        POINT,
        |t, p| {
            let q = t.act(p);
            [q.x, q.y, q.z]
        },
    )
}

/// Quaternion [x, y, z, w] -> rotation matrix, batched.
#[pyfunction]
fn so3_from_quaternion<'py>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, q, "q", QUAT, MAT3, read_quaternion, |r| {
        rows::<3, 3, 9>(r.matrix())
    })
}

/// Rotation matrix -> quaternion [x, y, z, w] with w >= 0, batched.
#[pyfunction]
fn so3_to_quaternion<'py>(
    py: Python<'py>,
    R: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    map1(py, R, "R", MAT3, QUAT, read_rotation, |r| r.to_quaternion())
}

/// Register the SE(3) functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(se3_exp, m)?)?;
    m.add_function(wrap_pyfunction!(se3_log_py, m)?)?;
    m.add_function(wrap_pyfunction!(se3_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(se3_adjoint, m)?)?;
    m.add_function(wrap_pyfunction!(se3_left_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(se3_right_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(se3_left_jacobian_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(se3_right_jacobian_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(se3_compose, m)?)?;
    m.add_function(wrap_pyfunction!(se3_plus, m)?)?;
    m.add_function(wrap_pyfunction!(se3_minus, m)?)?;
    m.add_function(wrap_pyfunction!(se3_transform_points, m)?)?;
    m.add_function(wrap_pyfunction!(so3_from_quaternion, m)?)?;
    m.add_function(wrap_pyfunction!(so3_to_quaternion, m)?)?;
    Ok(())
}
