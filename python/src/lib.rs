//! `sootpath._sootpath`: the native half of the Python package. Each function
//! does what the command of the same name does, through the same library
//! functions (`sootpath::commands`); the Python half (`sootpath/__init__.py`)
//! turns its files into tables. Runs go on a thread of their own with the GIL
//! released, while the calling thread watches for Ctrl-C.

use numpy::PyArray1;
use pyo3::exceptions::{PyException, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sootpath::commands;
use sootpath::study::sweep::{Sweep, SweepControl};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

pyo3::create_exception!(
    _sootpath,
    SootpathError,
    PyException,
    "A case, sweep or run directory sootpath refuses; the message is the one the command line prints after `error:`."
);

fn fail(message: String) -> PyErr {
    SootpathError::new_err(message)
}

/// Runs `work` on a thread of its own with the GIL released, checking for
/// Python signals every 20 ms: a Ctrl-C (KeyboardInterrupt, or whatever the
/// SIGINT handler raises) sets the flag `work` is given, waits for it to stop
/// at its next step and is raised in place of its result.
fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> Result<T, String> + Send,
) -> PyResult<T> {
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let worker = s.spawn(|| work(&stop));
        while !worker.is_finished() {
            // The GIL is let go while waiting, so other Python threads run.
            py.allow_threads(|| std::thread::sleep(Duration::from_millis(20)));
            if let Err(signal) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                // The work's own "interrupted" error gives way to the signal's.
                let _ = py.allow_threads(|| worker.join());
                return Err(signal);
            }
        }
        py.allow_threads(|| worker.join())
            .map_err(|_| PyRuntimeError::new_err("sootpath: the run panicked"))?
            .map_err(fail)
    })
}

/// A Python value as a TOML value; `key` names it in errors.
fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    use toml::Value;
    if let Ok(b) = v.downcast::<PyBool>() {
        return Ok(Value::Boolean(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        return Ok(Value::Table(to_table(d, key)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v.try_iter()?;
        return items
            .enumerate()
            .map(|(i, item)| to_toml(&item?, &format!("{key}[{i}]")))
            .collect::<PyResult<Vec<_>>>()
            .map(Value::Array);
    }
    // pathlib.Path and the like: as the string of the path.
    if v.hasattr("__fspath__")? {
        return to_toml(&v.call_method0("__fspath__")?, key);
    }
    // NumPy's scalars: integers have __index__, floats __float__.
    if v.hasattr("__index__")? {
        return Ok(Value::Integer(v.extract()?));
    }
    if v.hasattr("__float__")? {
        return Ok(Value::Float(v.extract()?));
    }
    Err(PyTypeError::new_err(format!(
        "key `{key}`: a {} cannot be given in a case (expected a bool, int, float, str, path, list or dict{})",
        v.get_type().name()?,
        if v.is_none() {
            "; leave the key out for its default"
        } else {
            ""
        }
    )))
}

fn to_table(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "a key in `{}` is not a string",
                if prefix.is_empty() {
                    "the case"
                } else {
                    prefix
                }
            ))
        })?;
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        t.insert(k, to_toml(&v, &key)?);
    }
    Ok(t)
}

/// The TOML text of a case or sweep given as a dict.
#[pyfunction]
fn to_toml_text(d: &Bound<'_, PyDict>) -> PyResult<String> {
    toml::to_string(&to_table(d, "")?).map_err(|e| PyTypeError::new_err(e.to_string()))
}

/// `set=` as the command line's `--set KEY=VALUE` arguments: a dict of
/// dotted keys and Python values, or a list of "KEY=VALUE" strings.
#[pyfunction]
#[pyo3(signature = (set=None))]
fn set_args(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(set) = set.filter(|s| !s.is_none()) else {
        return Ok(Vec::new());
    };
    if let Ok(d) = set.downcast::<PyDict>() {
        return d
            .iter()
            .map(|(k, v)| {
                let key: String = k.extract()?;
                Ok(format!("{key}={}", to_toml(&v, &key)?))
            })
            .collect();
    }
    if set.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "set: expected a dict of dotted keys and values, or a list of \"KEY=VALUE\" strings, not one string",
        ));
    }
    set.extract()
}

/// The case: a file, or TOML text (from a dict) whose origin is `case dict`.
fn load_case(
    path: Option<&Path>,
    text: Option<&str>,
    set: &[String],
) -> Result<sootpath::input::config::Case, String> {
    match (path, text) {
        (_, Some(text)) => sootpath::input::config::Case::from_toml_str(text, "case dict", set)
            .map_err(|e| e.to_string()),
        (path, None) => commands::load_case(path, set),
    }
}

/// `sootpath run`: runs the case and writes the run directory `out`.
/// Returns the run's notes and warnings.
#[pyfunction]
#[pyo3(signature = (case_path, case_text, set, out, threads=None, force=false, progress=false))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    case_path: Option<PathBuf>,
    case_text: Option<String>,
    set: Vec<String>,
    out: PathBuf,
    threads: Option<usize>,
    force: bool,
    progress: bool,
) -> PyResult<(Vec<String>, Vec<String>)> {
    interruptible(py, |stop| {
        let case = load_case(case_path.as_deref(), case_text.as_deref(), &set)?;
        let origin = match &case_path {
            Some(p) if case_text.is_none() => p.display().to_string(),
            _ => "case dict".to_string(),
        };
        let result =
            commands::run_case(&case, &origin, &out, threads, force, progress, Some(stop))?;
        commands::finish_run(&out, &result, force, &commands::checkpoint_path(&out))?;
        Ok((result.resolved.notes, result.resolved.warnings))
    })
}

/// `sootpath turbulence --json`, as JSON text.
#[pyfunction]
#[pyo3(signature = (case_path, case_text, set))]
fn turbulence(
    case_path: Option<PathBuf>,
    case_text: Option<String>,
    set: Vec<String>,
) -> PyResult<String> {
    let case = load_case(case_path.as_deref(), case_text.as_deref(), &set).map_err(fail)?;
    let origin = match (&case_path, &case_text) {
        (_, Some(_)) => "case dict".to_string(),
        (Some(p), None) => p.display().to_string(),
        (None, None) => "built-in baseline".to_string(),
    };
    let r = sootpath::run::resolve(&case).map_err(|e| fail(format!("{origin}: {e}")))?;
    serde_json::to_string(&commands::turbulence_json(&r)).map_err(|e| fail(e.to_string()))
}

/// `sootpath sweep`: runs the cases without a finished run directory, then
/// writes the tables and figures. Returns the points' warnings.
#[pyfunction]
#[pyo3(signature = (path, out, set, replicates=None, threads=None, force=false, progress=false))]
#[allow(clippy::too_many_arguments)]
fn sweep(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    set: Vec<String>,
    replicates: Option<u32>,
    threads: Option<usize>,
    force: bool,
    progress: bool,
) -> PyResult<Vec<String>> {
    interruptible(py, |stop| {
        let sw = Sweep::load_with(&path, &set, replicates)?;
        let mut control = SweepControl::new(commands::all_threads(threads)?);
        control.interrupt = Some(stop);
        control.quiet = !progress;
        control.force = force;
        let o = sootpath::study::sweep::run_sweep_with(&sw, &out, &control, &set)?;
        if o.interrupted {
            return Err(format!(
                "interrupted: finished cases are kept in {}",
                out.join("runs").display()
            ));
        }
        let tables = commands::write_sweep_tables(&sw, &out)?;
        sootpath::study::plot::draw_figures(&sw, &tables.rows, &out)?;
        tables.verdict(&sw, &o.failed)?;
        Ok(tables.warnings)
    })
}

/// `sootpath story --no-trajectories`: writes `<prefix>_story.csv`,
/// `_lineage.csv` and `_growth_paths.csv`; returns the story's text and
/// the particle's id.
#[pyfunction]
#[pyo3(signature = (dir, particle, prefix))]
fn story(dir: PathBuf, particle: Option<u32>, prefix: PathBuf) -> PyResult<(String, u32)> {
    use sootpath::study::story;
    let run = story::load_run_dir(&dir).map_err(fail)?;
    let s = story::story(&run, particle).map_err(fail)?;
    story::write_story(&s, &prefix).map_err(fail)?;
    Ok((s.text(), s.history.id))
}

/// A column of text cells as a NumPy array: int64 when every cell is a whole
/// number, float64 (NaN for empty cells) when every filled cell is a number,
/// otherwise an array of Python strings.
fn column<'py>(py: Python<'py>, cells: &[&str]) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(ints) = cells
        .iter()
        .map(|c| c.parse::<i64>())
        .collect::<Result<Vec<_>, _>>()
    {
        if !cells.is_empty() {
            return Ok(PyArray1::from_vec(py, ints).into_any());
        }
    }
    let floats = cells
        .iter()
        .map(|c| {
            if c.is_empty() {
                Ok(f64::NAN)
            } else {
                c.parse::<f64>()
            }
        })
        .collect::<Result<Vec<_>, _>>();
    if let Ok(floats) = floats {
        return Ok(PyArray1::from_vec(py, floats).into_any());
    }
    let objects: Vec<PyObject> = cells
        .iter()
        .map(|c| PyString::new(py, c).into_any().unbind())
        .collect();
    Ok(PyArray1::from_vec(py, objects).into_any())
}

/// A CSV file as its column names and one NumPy array per column. A file
/// without rows may lack even its header (the run writer writes none then).
#[pyfunction]
fn read_table<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Vec<String>, Vec<Bound<'py, PyAny>>)> {
    let bytes =
        std::fs::read(&path).map_err(|e| fail(format!("cannot read {}: {e}", path.display())))?;
    let bad = |e: csv::Error| fail(format!("{}: {e}", path.display()));
    let mut reader = csv::Reader::from_reader(&bytes[..]);
    let names: Vec<String> = reader
        .headers()
        .map_err(bad)?
        .iter()
        .map(String::from)
        .collect();
    let records = reader
        .records()
        .collect::<Result<Vec<_>, _>>()
        .map_err(bad)?;
    let columns = (0..names.len())
        .map(|k| {
            let cells: Vec<&str> = records.iter().map(|r| r.get(k).unwrap_or("")).collect();
            column(py, &cells)
        })
        .collect::<PyResult<_>>()?;
    Ok((names, columns))
}

#[pymodule]
fn _sootpath(m: &Bound<'_, PyModule>) -> PyResult<()> {
    sootpath::cpu::check().map_err(pyo3::exceptions::PyImportError::new_err)?;
    m.add("SootpathError", m.py().get_type::<SootpathError>())?;
    m.add("VERSION", sootpath::VERSION)?;
    m.add_function(wrap_pyfunction!(to_toml_text, m)?)?;
    m.add_function(wrap_pyfunction!(set_args, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(turbulence, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(story, m)?)?;
    m.add_function(wrap_pyfunction!(read_table, m)?)?;
    Ok(())
}
