//! Compiling a folder of model files for a build script: the whole of what `build.rs` does,
//! so that the build script stays a thin shell and this logic is tested here.
//!
//! [`compile_models`] reads every `*.lm` file of a folder (in name order), checks and derives
//! it with `model_dsl`, derives one extra system per mode count when the model declares
//! `variants modes = A .. B`, generates one module per system with [`crate::generate`], and
//! writes `<module>.rs` files and a `registry.rs` that lists them into the output folder
//! (atomically: a temporary file, then a rename; unchanged files are not rewritten, so their
//! modification times stay and nothing recompiles needlessly). [`compile_model_at_modes`]
//! does the same for one model file at a list of mode counts.
//!
//! This is the one module of the crate that does file IO, on purpose: it is the build-script
//! edge of code generation. It prints nothing and reads no environment variable; the caller
//! decides about both (see [`BuildOptions::dump_dir`]).

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use model_dsl::mechanics::{DeriveOptions, System, derive};

use crate::{CodegenError, GenerateOptions, generate, module_name};

/// Options of [`compile_models_with`].
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// A folder to which every generated file is also copied, for reading them (the
    /// `LMC_CODEGEN_DUMP_DIR` environment variable of `models/build.rs`).
    pub dump_dir: Option<PathBuf>,
}

/// One generated system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BuiltModel {
    /// The system's name (`frms`, `frms_m3`): the name programs select it by.
    pub name: String,
    /// The name of the model it was derived from (equal to `name` except for variants).
    pub model: String,
    /// The mode count asked for, for a variant.
    pub modes: Option<usize>,
    /// The module name in the generated code.
    pub module: String,
    /// The model's description.
    pub description: String,
    /// The number of states.
    pub n_states: usize,
    /// The model file, as given (under the folder passed to [`compile_models`]).
    pub source: PathBuf,
    /// The model file as shown in the banner: `<folder name>/<file name>`.
    pub display_path: String,
    /// The generated file in the output folder.
    pub generated: PathBuf,
}

/// What [`compile_models`] produced.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BuildReport {
    /// The model files read, in name order.
    pub inputs: Vec<PathBuf>,
    /// The generated systems, in the order of the registry: each model, then its variants.
    pub models: Vec<BuiltModel>,
    /// The registry file in the output folder.
    pub registry: PathBuf,
}

/// A model file that does not compile, with its diagnostics rendered against its source.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelFailure {
    /// The model file.
    pub path: PathBuf,
    /// The rendered diagnostics (`model_dsl::diagnostics::render`).
    pub rendered: String,
}

/// Why the models could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// Reading or writing a file failed.
    #[error("cannot {action} `{}`: {source}", path.display())]
    Io {
        /// What was being done ("read", "write", "list").
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
    /// One or more model files have errors; every file's diagnostics are included.
    #[error("{}", render_failures(.0))]
    Models(Vec<ModelFailure>),
    /// Two model files declare systems of the same name (or module name).
    #[error("the model name `{name}` is used by both `{}` and `{}`", first.display(), second.display())]
    DuplicateName {
        /// The name.
        name: String,
        /// The file that declared it first.
        first: PathBuf,
        /// The file that declared it again.
        second: PathBuf,
    },
    /// A model file could not be read (not a regular file, too large, not UTF-8, or an IO
    /// error); the message names the file.
    #[error(transparent)]
    Source(#[from] model_dsl::SourceError),
    /// A model file's name has a character other than letters, digits, `_`, `-` and `.`: the
    /// name is copied into generated code and messages, where such a character (a line break,
    /// a text-direction control) could change what the code says.
    #[error(
        "the model file name {} has characters other than letters, digits, `_`, `-` and `.`: \
         rename the file (for example to `{suggestion}`)",
        shown(.path)
    )]
    FileName {
        /// The file.
        path: PathBuf,
        /// A plain name for it.
        suggestion: String,
    },
    /// Code generation failed: a compiler bug.
    #[error(transparent)]
    Codegen(#[from] CodegenError),
}

fn render_failures(failures: &[ModelFailure]) -> String {
    let mut out = String::new();
    for f in failures {
        out.push_str(&f.rendered);
        if !f.rendered.ends_with('\n') {
            out.push('\n');
        }
    }
    out
}

/// A path for a message: in backticks, hidden characters escaped.
fn shown(path: &Path) -> String {
    format!(
        "`{}`",
        model_dsl::source::escape_hidden(&path.to_string_lossy())
    )
}

/// Whether a model file's name is plain: letters, digits, `_`, `-` and `.` only (Unicode
/// letters and digits included, which cannot end a line or reorder text).
fn is_plain_file_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// Refuses a model file whose name is not plain (see [`BuildError::FileName`]).
fn check_file_name(path: &Path) -> Result<(), BuildError> {
    let name = path.file_name().unwrap_or_default();
    match name.to_str() {
        Some(name) if is_plain_file_name(name) => Ok(()),
        _ => Err(BuildError::FileName {
            path: path.to_path_buf(),
            suggestion: name
                .to_string_lossy()
                .chars()
                .map(|c| {
                    if c.is_alphanumeric() || matches!(c, '_' | '-' | '.') {
                        c
                    } else {
                        '_'
                    }
                })
                .collect(),
        }),
    }
}

/// The model files (`*.lm`) directly inside `dir`, in name order.
///
/// A `.lm` entry whose name is not plain (see [`BuildError::FileName`]) or that is not a
/// regular file (a folder, a FIFO: [`model_dsl::SourceError::NotAFile`]) is an error rather
/// than skipped, so that a model never silently goes missing from a build.
pub fn model_files(dir: &Path) -> Result<Vec<PathBuf>, BuildError> {
    let io_error = |source| BuildError::Io {
        action: "list",
        path: dir.to_path_buf(),
        source,
    };
    let mut files = Vec::new();
    for entry in fs::read_dir(dir).map_err(io_error)? {
        let entry = entry.map_err(io_error)?;
        let path = entry.path();
        // `extension` needs no valid UTF-8: a name that is not is refused below.
        if path.extension().is_none_or(|e| e != "lm") {
            continue;
        }
        check_file_name(&path)?;
        // The metadata of what the entry points to (a link to a model file is fine).
        let metadata = fs::metadata(&path).map_err(|error| {
            BuildError::Source(model_dsl::SourceError::Io {
                path: path.clone(),
                error,
            })
        })?;
        if !metadata.is_file() {
            // Let the reader name what it is.
            model_dsl::read_model_file(&path)?;
        }
        files.push(path);
    }
    files.sort();
    Ok(files)
}

/// Compiles every model file of `dir` into `out_dir` (see the module documentation).
pub fn compile_models(dir: &Path, out_dir: &Path) -> Result<BuildReport, BuildError> {
    compile_models_with(dir, out_dir, &BuildOptions::default())
}

/// [`compile_models`] with options.
pub fn compile_models_with(
    dir: &Path,
    out_dir: &Path,
    options: &BuildOptions,
) -> Result<BuildReport, BuildError> {
    let inputs = model_files(dir)?;
    let folder = dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_default();
    let mut failures = Vec::new();
    let mut systems: Vec<DerivedSystem> = Vec::new();
    for path in &inputs {
        let source = model_dsl::read_model_file(path)?;
        let display_path = display_path(&folder, path);
        match derive_all(&source) {
            Ok(derived) => {
                let model = derived[0].0.name.clone();
                for (system, modes) in derived {
                    systems.push(DerivedSystem {
                        path: path.clone(),
                        model: model.clone(),
                        system,
                        modes,
                        display_path: display_path.clone(),
                    });
                }
            }
            Err(diagnostics) => failures.push(ModelFailure {
                path: path.clone(),
                rendered: model_dsl::diagnostics::render(&diagnostics, &display_path, &source),
            }),
        }
    }
    if !failures.is_empty() {
        return Err(BuildError::Models(failures));
    }
    write_systems(inputs, systems, out_dir, options)
}

/// Compiles one model file at each of the given mode counts into `out_dir`: one module per
/// mode count (`<model>_m<N>.rs`, as the variants of [`compile_models`]) and a `registry.rs`
/// listing them in the order of `modes`, in the same form as [`compile_models`] writes.
///
/// The model's own system and its declared `variants` are not generated: this is for a crate
/// that needs a few large variants (benchmarks at 64 modes) without building them into every
/// crate that includes the model folder's registry. A model without a field gets the same
/// system for every count, which fails with [`BuildError::DuplicateName`] when more than one
/// count is asked for.
pub fn compile_model_at_modes(
    path: &Path,
    modes: &[usize],
    out_dir: &Path,
    options: &BuildOptions,
) -> Result<BuildReport, BuildError> {
    check_file_name(path)?;
    let source = model_dsl::read_model_file(path)?;
    let folder = path
        .parent()
        .and_then(|d| d.canonicalize().ok())
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_default();
    let display_path = display_path(&folder, path);
    let derived = derive_at(&source, modes).map_err(|diagnostics| {
        BuildError::Models(vec![ModelFailure {
            path: path.to_path_buf(),
            rendered: model_dsl::diagnostics::render(&diagnostics, &display_path, &source),
        }])
    })?;
    let systems = derived
        .into_iter()
        .map(|(model, system, n)| DerivedSystem {
            path: path.to_path_buf(),
            model,
            system,
            modes: Some(n),
            display_path: display_path.clone(),
        })
        .collect();
    write_systems(vec![path.to_path_buf()], systems, out_dir, options)
}

/// The model file as shown in the banner: `<folder name>/<file name>`, or the file name alone
/// when the folder has no name.
fn display_path(folder: &str, path: &Path) -> String {
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if folder.is_empty() {
        file_name
    } else {
        format!("{folder}/{file_name}")
    }
}

/// Generates every system into `out_dir` with the registry listing them.
fn write_systems(
    inputs: Vec<PathBuf>,
    systems: Vec<DerivedSystem>,
    out_dir: &Path,
    options: &BuildOptions,
) -> Result<BuildReport, BuildError> {
    check_unique(&systems)?;
    fs::create_dir_all(out_dir).map_err(|source| BuildError::Io {
        action: "create",
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut models = Vec::new();
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    for DerivedSystem {
        path,
        model,
        system,
        modes,
        display_path,
    } in systems
    {
        let options = GenerateOptions {
            source_path: display_path.clone(),
        };
        let code = generate(&system, &options)?;
        let module = module_name(&system);
        let generated = out_dir.join(format!("{module}.rs"));
        files.push((generated.clone(), code));
        models.push(BuiltModel {
            name: system.name.clone(),
            model,
            modes,
            module,
            description: system.description.clone().unwrap_or_default(),
            n_states: system.states.len(),
            source: path,
            display_path,
            generated,
        });
    }
    let registry = out_dir.join("registry.rs");
    files.push((registry.clone(), registry_source(&models)));
    for (path, contents) in &files {
        write_atomically(path, contents)?;
        if let Some(dump) = &options.dump_dir {
            fs::create_dir_all(dump).map_err(|source| BuildError::Io {
                action: "create",
                path: dump.clone(),
                source,
            })?;
            if let Some(name) = path.file_name() {
                write_atomically(&dump.join(name), contents)?;
            }
        }
    }
    Ok(BuildReport {
        inputs,
        models,
        registry,
    })
}

/// A derived system with where it came from.
struct DerivedSystem {
    path: PathBuf,
    model: String,
    system: System,
    modes: Option<usize>,
    display_path: String,
}

/// The default system of a model file and, when it declares `variants modes = A .. B`, one
/// system per mode count, each with the mode count asked for.
fn derive_all(
    source: &str,
) -> Result<Vec<(System, Option<usize>)>, Vec<model_dsl::diagnostics::Diagnostic>> {
    let model = model_dsl::resolve::check(source)?;
    let mut out = vec![(derive(&model, &DeriveOptions::default())?, None)];
    if let Some((lo, hi)) = model.variants {
        for n in lo..=hi {
            let options = DeriveOptions {
                modes: Some(n),
                ..DeriveOptions::default()
            };
            out.push((derive(&model, &options)?, Some(n)));
        }
    }
    Ok(out)
}

/// The systems of a model at the given mode counts, each with the model's name and the count.
fn derive_at(
    source: &str,
    modes: &[usize],
) -> Result<Vec<(String, System, usize)>, Vec<model_dsl::diagnostics::Diagnostic>> {
    let model = model_dsl::resolve::check(source)?;
    modes
        .iter()
        .map(|&n| {
            let options = DeriveOptions {
                modes: Some(n),
                ..DeriveOptions::default()
            };
            Ok((model.name.clone(), derive(&model, &options)?, n))
        })
        .collect()
}

/// Every system name, and every module name, is used once.
fn check_unique(systems: &[DerivedSystem]) -> Result<(), BuildError> {
    type Seen<'a> = std::collections::BTreeMap<String, &'a PathBuf>;
    let (mut names, mut modules): (Seen<'_>, Seen<'_>) = Default::default();
    for d in systems {
        for (seen, name) in [
            (&mut names, d.system.name.clone()),
            (&mut modules, module_name(&d.system)),
        ] {
            if let Some(first) = seen.get(&name) {
                return Err(BuildError::DuplicateName {
                    name,
                    first: (*first).clone(),
                    second: d.path.clone(),
                });
            }
            seen.insert(name, &d.path);
        }
    }
    Ok(())
}

/// Writes `contents` to `path` through a temporary file in the same folder and a rename, so
/// that a reader never sees half a file; leaves an identical file untouched.
fn write_atomically(path: &Path, contents: &str) -> Result<(), BuildError> {
    if fs::read_to_string(path).is_ok_and(|existing| existing == contents) {
        return Ok(());
    }
    let io_error = |source| BuildError::Io {
        action: "write",
        path: path.to_path_buf(),
        source,
    };
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(format!(".tmp{}", std::process::id()));
    let temporary = PathBuf::from(temporary);
    fs::write(&temporary, contents).map_err(io_error)?;
    fs::rename(&temporary, path).map_err(|e| {
        let _ = fs::remove_file(&temporary);
        io_error(e)
    })
}

/// A string as a Rust string literal.
fn literal(s: &str) -> String {
    format!("{s:?}")
}

/// The registry: includes every generated module and lists them with their metadata, so that
/// a crate gets every model of its folder by including this one file.
///
/// Paths in `include!`/`include_str!` are absolute (taken from the build), so the registry
/// can be included from any file of the crate.
fn registry_source(models: &[BuiltModel]) -> String {
    let mut out = String::from(
        "// The registry of the compiled models.\n\
         // Generated by lmc codegen, do not edit: add or change model files instead.\n\n",
    );
    for m in models {
        out.push_str(&format!(
            "include!({});\n",
            literal(&m.generated.to_string_lossy())
        ));
    }
    out.push_str(
        "\n/// A compiled model and what is known about it without building it.\n\
         #[derive(Clone, Copy, Debug)]\n\
         #[allow(dead_code, unreachable_pub)]\n\
         pub struct BuiltinModel {\n\
         \x20   /// The name to select it by (`frms`, `frms_m3`).\n\
         \x20   pub name: &'static str,\n\
         \x20   /// The model it was derived from (equal to `name` except for variants).\n\
         \x20   pub model: &'static str,\n\
         \x20   /// The mode count of a variant.\n\
         \x20   pub modes: ::core::option::Option<usize>,\n\
         \x20   /// The model's description.\n\
         \x20   pub description: &'static str,\n\
         \x20   /// The number of states.\n\
         \x20   pub n_states: usize,\n\
         \x20   /// The model file, as `<folder>/<file>`.\n\
         \x20   pub source_path: &'static str,\n\
         \x20   /// The model file's text.\n\
         \x20   pub source: &'static str,\n\
         \x20   /// The generated code.\n\
         \x20   pub generated: &'static str,\n\
         \x20   /// A fresh instance with the parameter values of the model file.\n\
         \x20   pub make: fn() -> ::std::boxed::Box<dyn ::runtime::DaeModel + Send>,\n\
         }\n\n\
         /// Every compiled model: each model of the folder in file-name order, then its variants.\n\
         #[allow(dead_code, unreachable_pub)]\n\
         pub static BUILTIN_MODELS: &[BuiltinModel] = &[\n",
    );
    for m in models {
        let source = m.source.canonicalize().unwrap_or_else(|_| m.source.clone());
        out.push_str(&format!(
            "    BuiltinModel {{\n        name: {},\n        model: {},\n        modes: {},\n        \
             description: {},\n        n_states: {},\n        source_path: {},\n        \
             source: include_str!({}),\n        generated: include_str!({}),\n        \
             make: || ::std::boxed::Box::new({}::Model::new()),\n    }},\n",
            literal(&m.name),
            literal(&m.model),
            match m.modes {
                Some(n) => format!("::core::option::Option::Some({n})"),
                None => "::core::option::Option::None".to_owned(),
            },
            literal(&m.description),
            m.n_states,
            literal(&m.display_path),
            literal(&source.to_string_lossy()),
            literal(&m.generated.to_string_lossy()),
            m.module,
        ));
    }
    out.push_str(
        "];\n\n/// The names of every compiled model, in the order of `BUILTIN_MODELS`.\n",
    );
    out.push_str("#[allow(dead_code, unreachable_pub)]\npub static BUILTIN_NAMES: &[&str] = &[\n");
    for m in models {
        out.push_str(&format!("    {},\n", literal(&m.name)));
    }
    out.push_str("];\n");
    out
}
