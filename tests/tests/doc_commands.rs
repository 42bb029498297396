//! Every shell command that README.md and docs/*.md quote runs, as written, and passes: a stale
//! command in a doc fails this test.
//!
//! What counts as a command:
//! - each command line of a fenced `sh` or `bash` block, joined with its `\` continuations (a
//!   line that is only a `# comment` is not one);
//! - an inline code span that starts with one of the project's binaries ([`BINARIES`]) or
//!   `cargo` (after an optional `sudo`), followed by at least one word (a bare `auvms` is a
//!   name, not a command).
//!
//! How each runs:
//! - In a scratch folder of its own (a block's lines in one folder, in order), through `bash -c`,
//!   with the workspace's `target/release` first on `PATH`. Files of the repository that a
//!   command names by a relative path (`scenarios/holdout.toml`, `gains/tuned.toml`) are copied
//!   into the scratch folder first, so the command reads them as from the repository's root, and
//!   what it writes stays in the scratch folder.
//! - Every `--prefix VALUE` is replaced by a prefix of this test run's own (the same value of one
//!   block by the same prefix), so that two runs of the test, or a deployment on the machine,
//!   never share services.
//! - A command that ends in `&` starts in the background. Once the block's last command has
//!   finished, background processes get [`BACKGROUND_GRACE`] to end by themselves (a controller
//!   with `--runs 1`), then are stopped (SIGTERM); one that ended by itself with a failure fails
//!   the block.
//! - `cargo run`, `cargo build` and `cargo bench` are not run but checked: `cargo build --release
//!   --offline` of the same packages, targets and features, in the workspace (what `cargo test
//!   --release` has built already, so it is quick). `cargo test` must be marked (recursion).
//! - A synopsis, a command with a placeholder word (`FILE`, `KEY=VALUE`, `DIR...`, `<pid>`, or in
//!   a span `paper|tuned`), or a span of a binary and one subcommand (`auvms sweep`), cannot run as
//!   written: its (sub)command's `--help` must succeed and name every `--option` it uses.
//! - Identical spans (with identical markers) run once.
//!
//! Markers, HTML comments in the doc itself, on the lines right before a fenced block or right
//! after a span, say what cannot run as written:
//! - `<!-- not run: REASON -->`, REASON one of [`NOT_RUN_REASONS`];
//! - `<!-- shortened: FROM -> TO; ... -->` for a command that runs for minutes as written: it runs
//!   with each FROM replaced by its TO, and every FROM must occur in the command (or block);
//! - `<!-- exit status: N -->`: the last command ends with status N (a demonstrated crash);
//! - `<!-- file: NAME -->` before a fenced block of any language: the block's text is written as
//!   NAME into the scratch folder of every command of that page (a config or scenario the page
//!   shows and its commands use).
//!
//! A failing command, a marker of an unknown kind or reason, a substitution that matches nothing,
//! or a marker next to no command fails the test with the doc's file and line, the command, its
//! exit status and the tail of its stderr.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use auvms_process::ChildProcess;
use auvms_tests::{binary, machine_shared, unique_prefix, workspace_root, ScratchDir};

/// The project's binaries: a span that starts with one of them (or `cargo`) is a command.
const BINARIES: &[&str] = &["auvms", "auvms-controller", "auvms-plant", "auvms-bridge"];

/// Why a command may stay unrun, as a `<!-- not run: REASON -->` marker says.
const NOT_RUN_REASONS: &[&str] = &[
    "needs root",
    "needs a second host",
    "needs a cluster",
    "cargo test",
];

/// Longest a command may take, shortened or not.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(240);

/// How long background processes may take to end by themselves after a block's last command.
const BACKGROUND_GRACE: Duration = Duration::from_secs(10);

/// Lines of stderr a failure shows.
const STDERR_TAIL_LINES: usize = 15;

/// Commands run at once (most of them wait on a 1 kHz clock, not on a core).
const WORKERS: usize = 2;

#[derive(Debug, Clone, PartialEq, Eq)]
enum Marker {
    NotRun(String),
    Shortened(Vec<(String, String)>),
    ExitStatus(i32),
    File(String),
}

/// One command as the doc writes it.
#[derive(Debug, Clone, PartialEq, Eq)]
struct DocCommand {
    line: usize,
    text: String,
}

/// What runs together: a fenced block's commands in one folder, or one span.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Group {
    file: String,
    /// The block's fence line, or the span's line.
    line: usize,
    is_span: bool,
    commands: Vec<DocCommand>,
    markers: Vec<Marker>,
    /// The page's `<!-- file: NAME -->` blocks, as (NAME, text).
    files: Vec<(String, String)>,
}

impl Group {
    fn not_run(&self) -> bool {
        self.markers.iter().any(|m| matches!(m, Marker::NotRun(_)))
    }

    fn exit_status(&self) -> i32 {
        self.markers
            .iter()
            .find_map(|m| match m {
                Marker::ExitStatus(code) => Some(*code),
                _ => None,
            })
            .unwrap_or(0)
    }
}

/// A marker comment at the start of `text` (`<!-- ... -->`), if it is one of ours; `Err` for a
/// marker of an unknown reason or form.
fn parse_marker(text: &str) -> Option<Result<Marker, String>> {
    let body = text.trim_start().strip_prefix("<!--")?;
    let body = body[..body.find("-->")?].trim();
    let (kind, value) = body.split_once(':')?;
    let value = value.trim();
    let parsed = match kind.trim() {
        "not run" if NOT_RUN_REASONS.contains(&value) => Ok(Marker::NotRun(value.into())),
        "not run" => Err(format!(
            "marker `not run: {value}`: unknown reason (allowed: {})",
            NOT_RUN_REASONS.join(", ")
        )),
        "shortened" => value
            .split(';')
            .map(|s| match s.split_once("->") {
                Some((from, to)) if !from.trim().is_empty() => {
                    Ok((from.trim().to_string(), to.trim().to_string()))
                }
                _ => Err(format!(
                    "marker `shortened: {value}`: `{s}` is not `FROM -> TO`"
                )),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Marker::Shortened),
        "exit status" => value
            .parse()
            .map(Marker::ExitStatus)
            .map_err(|_| format!("marker `exit status: {value}`: not a number")),
        "file" if !value.is_empty() && !value.contains("..") && !value.starts_with('/') => {
            Ok(Marker::File(value.into()))
        }
        "file" => Err(format!("marker `file: {value}`: not a relative file name")),
        _ => return None,
    };
    Some(parsed)
}

/// The commands of a fenced block's lines (`first_line` is the line after the fence).
fn block_commands(lines: &[&str], first_line: usize) -> Vec<DocCommand> {
    let mut commands = Vec::new();
    let mut pending: Option<DocCommand> = None;
    for (i, raw) in lines.iter().enumerate() {
        let line = raw.trim();
        let (text, continues) = match line.strip_suffix('\\') {
            Some(head) => (head.trim_end(), true),
            None => (line, false),
        };
        match pending.as_mut() {
            Some(command) => {
                command.text.push(' ');
                command.text.push_str(text);
            }
            None if text.is_empty() || text.starts_with('#') => continue,
            None => {
                pending = Some(DocCommand {
                    line: first_line + i,
                    text: text.to_string(),
                })
            }
        }
        if !continues {
            commands.extend(pending.take());
        }
    }
    commands.extend(pending);
    commands
}

/// Whether an inline span is a command: a project binary or `cargo` (after an optional `sudo`),
/// then at least one word.
fn is_command_span(span: &str) -> bool {
    let mut words = span.split_whitespace().peekable();
    words.next_if_eq(&"sudo");
    let first = words.next().unwrap_or("");
    (first == "cargo" || BINARIES.contains(&first)) && words.next().is_some()
}

/// Collects what an extraction finds; `used` are the lines whose markers belong to a command.
#[derive(Default)]
struct Extraction {
    groups: Vec<Group>,
    errors: Vec<String>,
    used: Vec<usize>,
    files: Vec<(String, String)>,
}

impl Extraction {
    /// The marker at `text`, which is on line index `line`; errors are recorded.
    fn marker(&mut self, file: &str, line: usize, text: &str) -> Option<Marker> {
        let parsed = parse_marker(text)?;
        self.used.push(line);
        parsed
            .map_err(|e| self.errors.push(format!("{file}:{}: {e}", line + 1)))
            .ok()
    }
}

/// Every command group of one doc, and the errors of its markers.
fn extract(file: &str, text: &str) -> (Vec<Group>, Vec<String>) {
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Extraction::default();
    let mut i = 0;
    while i < lines.len() {
        let Some(info) = lines[i].trim_start().strip_prefix("```") else {
            i += 1;
            continue;
        };
        let end = (i + 1..lines.len())
            .find(|&j| lines[j].trim_start().starts_with("```"))
            .unwrap_or(lines.len());
        // The markers on the lines above the fence (blank lines between them allowed).
        let mut markers = Vec::new();
        for j in (0..i).rev() {
            if lines[j].trim().is_empty() {
                continue;
            }
            match found.marker(file, j, lines[j]) {
                Some(marker) => markers.push(marker),
                None if found.used.last() == Some(&j) => {}
                None => break,
            }
        }
        let body = &lines[i + 1..end];
        for marker in &markers {
            if let Marker::File(name) = marker {
                found.files.push((name.clone(), body.join("\n") + "\n"));
            }
        }
        let language = info.split_whitespace().next().unwrap_or("");
        if matches!(language, "sh" | "bash") {
            found.groups.push(Group {
                file: file.into(),
                line: i + 1,
                is_span: false,
                commands: block_commands(body, i + 2),
                markers,
                files: Vec::new(),
            });
        }
        i = end + 1;
    }
    // Spans: outside fences, backtick pairs within one paragraph (a span may wrap a line).
    let mut in_fence = false;
    let mut paragraph: Vec<(usize, &str)> = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let fence = line.trim_start().starts_with("```");
        in_fence ^= fence;
        if fence || in_fence || line.trim().is_empty() {
            spans_of_paragraph(file, &paragraph, &mut found);
            paragraph.clear();
        } else {
            paragraph.push((i, line));
        }
    }
    spans_of_paragraph(file, &paragraph, &mut found);
    // Stray markers: outside fences and code spans (where a page may show one).
    let mut in_fence = false;
    for (i, line) in lines.iter().enumerate() {
        in_fence ^= line.trim_start().starts_with("```");
        if in_fence || found.used.contains(&i) {
            continue;
        }
        let prose: String = line.split('`').step_by(2).collect();
        for (at, _) in prose.match_indices("<!--") {
            match parse_marker(&prose[at..]) {
                Some(Err(e)) => found.errors.push(format!("{file}:{}: {e}", i + 1)),
                Some(Ok(_)) => found.errors.push(format!(
                    "{file}:{}: a marker before no block and after no span",
                    i + 1
                )),
                None => {}
            }
        }
    }
    let mut groups = found.groups;
    for group in &mut groups {
        group.files.clone_from(&found.files);
    }
    groups.sort_by_key(|g| g.line);
    (groups, found.errors)
}

/// The command spans of one paragraph (`(line index, text)`), each with the markers right after it.
fn spans_of_paragraph(file: &str, paragraph: &[(usize, &str)], found: &mut Extraction) {
    // The paragraph as one string, with the line index of every byte's line.
    let mut joined = String::new();
    let mut line_of = Vec::new();
    for (index, text) in paragraph {
        joined.push_str(text);
        joined.push('\n');
        line_of.extend(std::iter::repeat_n(*index, text.len() + 1));
    }
    let mut at = 0;
    while let Some(open) = joined[at..].find('`').map(|o| at + o) {
        let ticks = joined[open..].chars().take_while(|&c| c == '`').count();
        let fence = "`".repeat(ticks);
        let Some(close) = joined[open + ticks..]
            .find(&fence)
            .map(|c| open + ticks + c)
        else {
            break;
        };
        at = close + ticks;
        let words: Vec<&str> = joined[open + ticks..close].split_whitespace().collect();
        let span = words.join(" ");
        if !is_command_span(&span) {
            continue;
        }
        let mut markers = Vec::new();
        let mut after = at;
        loop {
            let rest = joined[after..].trim_start_matches([' ', '\t']);
            let marker_at = joined.len() - rest.len();
            let Some(end) = rest.find("-->").filter(|_| rest.starts_with("<!--")) else {
                break;
            };
            if parse_marker(rest).is_none() {
                break;
            }
            markers.extend(found.marker(file, line_of[marker_at], rest));
            after = marker_at + end + 3;
        }
        found.groups.push(Group {
            file: file.into(),
            line: line_of[open] + 1,
            is_span: true,
            commands: vec![DocCommand {
                line: line_of[open] + 1,
                text: span,
            }],
            markers,
            files: Vec::new(),
        });
    }
}

/// A word that stands for something the reader fills in. In a span, `a|b` offers choices; in a
/// block `|` is a pipe.
fn is_placeholder(word: &str, is_span: bool) -> bool {
    let stem = word.trim_matches(|c| c == '"' || c == '\'');
    let stem = stem.split(['=', '/', '.']).next().unwrap_or("");
    word.contains("...")
        || (word.contains('<') && word.contains('>'))
        || (is_span && word.contains('|'))
        || (stem.starts_with(|c: char| c.is_ascii_uppercase())
            && stem.chars().all(|c| c.is_ascii_uppercase() || c == '_'))
}

/// A command that cannot run as written, only be checked against its `--help`.
fn is_synopsis(command: &str, is_span: bool) -> bool {
    let words: Vec<&str> = command.split_whitespace().collect();
    (is_span && words.len() == 2 && !words[1].starts_with('-'))
        || words.iter().any(|w| is_placeholder(w, is_span))
}

fn path_with_binaries() -> String {
    let release = binary("auvms")
        .parent()
        .expect("binaries have a folder")
        .to_path_buf();
    match std::env::var_os("PATH") {
        Some(path) => format!("{}:{}", release.display(), path.to_string_lossy()),
        None => release.display().to_string(),
    }
}

fn shell(script: &str, dir: &Path) -> Command {
    let mut command = Command::new("bash");
    command
        .args(["-c", script])
        .current_dir(dir)
        .env("PATH", path_with_binaries());
    command
}

/// Runs `script` in `dir`, expecting exit status `expected`; `Err` with the status and stderr's
/// tail otherwise.
fn run_shell(script: &str, dir: &Path, log: &Path, expected: i32) -> Result<(), String> {
    let mut child = ChildProcess::spawn(&mut shell(script, dir), log).map_err(|e| e.to_string())?;
    match child.wait_exit(COMMAND_TIMEOUT) {
        Ok(status) if status.code() == Some(expected) => Ok(()),
        Ok(status) => Err(format!(
            "{status} (expected exit status {expected})\n{}",
            stderr_tail(&child.log())
        )),
        Err(e) => {
            let _ = child.kill();
            Err(format!("{e}\n{}", stderr_tail(&child.log())))
        }
    }
}

fn stderr_tail(log: &str) -> String {
    let lines: Vec<&str> = log.lines().collect();
    let tail = &lines[lines.len().saturating_sub(STDERR_TAIL_LINES)..];
    format!("stderr (last lines):\n  {}", tail.join("\n  "))
}

/// `--prefix X` (or `--prefix=X`) with X replaced by this run's own prefix for X.
fn with_unique_prefixes(command: &str, prefixes: &mut Vec<(String, String)>) -> String {
    let mut unique = |value: &str| -> String {
        if let Some((_, new)) = prefixes.iter().find(|(old, _)| old == value) {
            return new.clone();
        }
        let new = unique_prefix(&format!("doc-{value}"));
        prefixes.push((value.into(), new.clone()));
        new
    };
    let mut out = Vec::new();
    let mut words = command.split(' ');
    while let Some(word) = words.next() {
        if word == "--prefix" {
            out.push(word.to_string());
            out.extend(words.next().map(&mut unique));
        } else if let Some(value) = word.strip_prefix("--prefix=") {
            out.push(format!("--prefix={}", unique(value)));
        } else {
            out.push(word.to_string());
        }
    }
    out.join(" ")
}

/// Writes the page's files, and copies the repository's files that `command` names by a
/// relative path, into `dir`.
fn prepare_folder(group: &Group, command: &str, root: &Path, dir: &Path) -> Result<(), String> {
    let copy = |name: &str, write: &dyn Fn(&Path) -> std::io::Result<()>| {
        let target = dir.join(name);
        std::fs::create_dir_all(target.parent().unwrap_or(dir))
            .and_then(|()| write(&target))
            .map_err(|e| format!("writing {name} into the scratch folder: {e}"))
    };
    for (name, text) in &group.files {
        copy(name, &|target| std::fs::write(target, text))?;
    }
    for word in command.split_whitespace() {
        let word = word.rsplit('=').next().unwrap_or(word);
        let word = word.trim_matches(|c| c == '"' || c == '\'');
        if word.is_empty() || word.starts_with(['-', '/', '$', '~']) || word.contains("..") {
            continue;
        }
        let source = root.join(word);
        if source.is_file() {
            copy(word, &|target| std::fs::copy(&source, target).map(|_| ()))?;
        }
    }
    Ok(())
}

/// `cargo build --release --offline` of what a `cargo run|build|bench` command builds.
fn cargo_build_check(command: &str) -> Result<String, String> {
    let words: Vec<&str> = command.split_whitespace().collect();
    let verb = words.get(1).copied().unwrap_or("");
    let mut check = vec!["cargo", "build", "--release", "--offline"];
    let mut names_bench = false;
    let mut rest = words.iter().skip(2);
    while let Some(&word) = rest.next() {
        match word {
            "--" => break,
            "--release" => {}
            "--workspace" | "--all-features" | "--benches" | "--examples" | "--bins" => {
                check.push(word)
            }
            "-p" | "--package" | "--bin" | "--example" | "--bench" | "--features" | "-F" => {
                names_bench |= word == "--bench";
                check.push(word);
                check.extend(rest.next());
            }
            _ if word.starts_with('#') => break,
            _ => return Err(format!("`{word}`: not an option this test can check")),
        }
    }
    match verb {
        "run" | "build" => {}
        "bench" if !names_bench => check.push("--benches"),
        "bench" => {}
        _ => {
            return Err(format!(
                "`cargo {verb}` is checked only for run, build and bench: mark it"
            ))
        }
    }
    Ok(check.join(" "))
}

/// Checks a synopsis against its (sub)command's `--help`.
fn check_synopsis(command: &str, is_span: bool, dir: &Path) -> Result<(), String> {
    let words: Vec<&str> = command.split_whitespace().collect();
    let words = match words.first() {
        Some(&"sudo") => &words[1..],
        _ => &words[..],
    };
    let mut help = vec![words[0]];
    help.extend(
        words[1..]
            .iter()
            .take_while(|w| {
                !is_placeholder(w, is_span)
                    && w.starts_with(|c: char| c.is_ascii_lowercase())
                    && w.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            })
            .copied(),
    );
    help.push("--help");
    let help = help.join(" ");
    let output = shell(&help, dir).output().map_err(|e| e.to_string())?;
    let mut text = String::from_utf8_lossy(&output.stdout).into_owned();
    text.push_str(&String::from_utf8_lossy(&output.stderr));
    if !output.status.success() {
        return Err(format!(
            "`{help}`: {}\n{}",
            output.status,
            stderr_tail(&text)
        ));
    }
    for option in words.iter().filter(|w| w.starts_with("--") && w.len() > 2) {
        let option = option.split('=').next().unwrap_or(option);
        let named = text.match_indices(option).any(|(at, _)| {
            !text[at + option.len()..]
                .starts_with(|c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        });
        if !named {
            return Err(format!("`{help}` names no option `{option}`"));
        }
    }
    Ok(())
}

/// The group's commands with the marker's substitutions made; `Err` for one that matches nothing.
fn shortened(group: &Group) -> Result<Vec<DocCommand>, String> {
    let mut commands = group.commands.clone();
    for marker in &group.markers {
        let Marker::Shortened(substitutions) = marker else {
            continue;
        };
        for (from, to) in substitutions {
            let mut matched = false;
            for command in &mut commands {
                if command.text.contains(from.as_str()) {
                    matched = true;
                    command.text = command.text.replace(from.as_str(), to);
                }
            }
            if !matched {
                return Err(format!(
                    "marker `shortened: {from} -> {to}`: `{from}` is not in it"
                ));
            }
        }
    }
    Ok(commands)
}

/// Runs one group; every failure as `file:line: message`.
fn run_group(group: &Group, root: &Path) -> Vec<String> {
    let at = |line: usize, text: &str, message: &str| {
        format!("{}:{line}: `{text}`: {message}", group.file)
    };
    if group.not_run() {
        for command in &group.commands {
            eprintln!("{}:{}: not run: {}", group.file, command.line, command.text);
        }
        return Vec::new();
    }
    let commands = match shortened(group) {
        Ok(commands) => commands,
        Err(e) => return vec![at(group.line, &group.commands[0].text, &e)],
    };
    let scratch = ScratchDir::new("doc-commands");
    let logs = ScratchDir::new("doc-commands-logs");
    let mut prefixes = Vec::new();
    let mut background = Vec::new();
    let mut failures = Vec::new();
    for (n, command) in commands.iter().enumerate() {
        let log = logs.path().join(format!("{n}.stderr"));
        let text = command.text.as_str();
        let expected = if n + 1 == commands.len() {
            group.exit_status()
        } else {
            0
        };
        let how = if is_synopsis(text, group.is_span) {
            "checked against --help"
        } else if text.starts_with("cargo ") {
            "checked by cargo build"
        } else if text.ends_with('&') {
            "run in the background"
        } else {
            "run"
        };
        eprintln!("{}:{}: {how}: {text}", group.file, command.line);
        let result = if text.starts_with("cargo test") {
            Err("`cargo test` runs only marked `<!-- not run: cargo test -->`".to_string())
        } else if is_synopsis(text, group.is_span) {
            check_synopsis(text, group.is_span, scratch.path())
        } else if text.starts_with("cargo ") {
            cargo_build_check(text).and_then(|check| {
                run_shell(&check, root, &log, 0).map_err(|e| format!("(checked as `{check}`) {e}"))
            })
        } else {
            let script = with_unique_prefixes(text, &mut prefixes);
            prepare_folder(group, &script, root, scratch.path()).and_then(|()| {
                match script.strip_suffix('&') {
                    Some(head) => {
                        let mut bash = shell(&format!("exec {}", head.trim()), scratch.path());
                        let child =
                            ChildProcess::spawn(&mut bash, &log).map_err(|e| e.to_string())?;
                        background.push(Background {
                            doc: command.clone(),
                            script: script.clone(),
                            child,
                        });
                        Ok(())
                    }
                    None => run_shell(&script, scratch.path(), &log, expected)
                        .map_err(|e| format!("(run as `{script}`) {e}")),
                }
            })
        };
        if let Err(e) = result {
            failures.push(at(command.line, text, &e));
            break;
        }
    }
    failures.extend(stop_background(background, &at));
    failures
}

/// A command a block started in the background.
struct Background {
    /// As the doc writes it.
    doc: DocCommand,
    /// As it runs (own prefixes, substitutions made).
    script: String,
    child: ChildProcess,
}

/// Gives the background processes [`BACKGROUND_GRACE`] to end, then stops them; the failures of
/// those that ended by themselves.
fn stop_background(
    mut background: Vec<Background>,
    at: &dyn Fn(usize, &str, &str) -> String,
) -> Vec<String> {
    let deadline = Instant::now() + BACKGROUND_GRACE;
    while Instant::now() < deadline
        && background
            .iter_mut()
            .any(|b| matches!(b.child.try_status(), Ok(None)))
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut failures = Vec::new();
    for Background { doc, script, child } in &mut background {
        if let Ok(Some(status)) = child.try_status() {
            if !status.success() {
                failures.push(at(
                    doc.line,
                    &doc.text,
                    &format!(
                        "(run in the background as `{script}`) {status}\n{}",
                        stderr_tail(&child.log())
                    ),
                ));
            }
        }
        let _ = child.stop();
    }
    failures
}

/// README.md and docs/*.md, as (name relative to the root, text).
fn docs(root: &Path) -> Vec<(String, String)> {
    let mut pages: Vec<String> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ is readable")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .map(|n| format!("docs/{n}"))
        .collect();
    pages.sort();
    std::iter::once("README.md".to_string())
        .chain(pages)
        .map(|n| {
            let text =
                std::fs::read_to_string(root.join(&n)).unwrap_or_else(|e| panic!("{n}: {e}"));
            (n, text)
        })
        .collect()
}

#[test]
fn doc_commands_run_as_written() {
    let _machine = machine_shared();
    let root = workspace_root();
    let mut groups = Vec::new();
    let mut failures = Vec::new();
    for (name, text) in docs(&root) {
        let (found, errors) = extract(&name, &text);
        groups.extend(found);
        failures.extend(errors);
    }
    let mut seen = Vec::new();
    groups.retain(|g| {
        let key = (
            g.commands[0].text.clone(),
            g.markers.clone(),
            g.files.clone(),
        );
        let new = !g.is_span || !seen.contains(&key);
        seen.push(key);
        new
    });
    // The longest first, so that the workers end together: blocks, then spans.
    groups.sort_by_key(|g| g.is_span);
    let next = AtomicUsize::new(0);
    let found = Mutex::new(failures);
    std::thread::scope(|scope| {
        for _ in 0..WORKERS {
            scope.spawn(|| {
                while let Some(group) = groups.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let start = Instant::now();
                    let failed = run_group(group, &root);
                    eprintln!(
                        "{}:{}: {:.1} s",
                        group.file,
                        group.line,
                        start.elapsed().as_secs_f64()
                    );
                    found
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .extend(failed);
                }
            });
        }
    });
    let failures = found.into_inner().unwrap_or_else(|p| p.into_inner());
    assert!(
        failures.is_empty(),
        "{} doc command(s) failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn doc_extractor_reads_blocks_spans_and_markers() {
    let page = "\
Run `auvms run task1 --mode lockstep`<!-- shortened: task1 -> task2 --> or `auvms`, and
`auvms-plant serve
  --prefix x` wraps; `sudo auvms bench --secs 30`<!-- not run: needs root -->.

<!-- not run: needs root -->
```sh
# a comment
sudo install a \\
  b
auvms-controller --prefix demo &
```

<!-- file: a.toml -->
```toml
auvms = 1
```
<!-- not run: too slow -->
<!-- exit status: 70 -->
A page may show a marker, `<!-- not run: needs root -->`, in a span.
";
    let (groups, errors) = extract("page.md", page);
    let texts: Vec<Vec<&str>> = groups
        .iter()
        .map(|g| g.commands.iter().map(|c| c.text.as_str()).collect())
        .collect();
    assert_eq!(
        texts,
        vec![
            vec!["auvms run task1 --mode lockstep"],
            vec!["auvms-plant serve --prefix x"],
            vec!["sudo auvms bench --secs 30"],
            vec!["sudo install a b", "auvms-controller --prefix demo &"],
        ]
    );
    assert_eq!(
        groups[0].markers,
        vec![Marker::Shortened(vec![("task1".into(), "task2".into())])]
    );
    assert_eq!(groups[1].line, 2);
    assert!(groups[1].markers.is_empty());
    assert_eq!(groups[2].markers, vec![Marker::NotRun("needs root".into())]);
    assert_eq!(groups[3].markers, vec![Marker::NotRun("needs root".into())]);
    assert_eq!(groups[3].commands[0].line, 8);
    assert_eq!(
        groups[3].files,
        vec![("a.toml".to_string(), "auvms = 1\n".to_string())]
    );
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(
        errors[0].starts_with("page.md:17: marker `not run: too slow`"),
        "{errors:?}"
    );
    assert_eq!(
        errors[1],
        "page.md:18: a marker before no block and after no span"
    );

    assert!(is_synopsis("auvms tune --write FILE", true));
    assert!(is_synopsis("auvms run ... --gains paper|tuned", true));
    assert!(is_synopsis("auvms sweep", true));
    assert!(!is_synopsis("auvms-controller --print-config", true));
    assert!(!is_synopsis("auvms run task1 --mode lockstep", true));
    assert!(!is_synopsis(
        "seq 0 15 | parallel -j4 auvms sweep --shard {}/16",
        false
    ));
    let mut prefixes = Vec::new();
    let a = with_unique_prefixes(
        "auvms-plant serve --prefix demo --duration-s 5",
        &mut prefixes,
    );
    let b = with_unique_prefixes("auvms-controller --prefix=demo", &mut prefixes);
    assert!(!a.contains(" demo "), "{a}");
    assert_eq!(
        a.split(' ').nth(3),
        b.strip_prefix("auvms-controller --prefix=")
    );
    assert_eq!(
        cargo_build_check("cargo run --release -p auvms-tools --bin auvms -- run task1"),
        Ok("cargo build --release --offline -p auvms-tools --bin auvms".into())
    );
    assert_eq!(
        cargo_build_check("cargo bench -p auvms-control"),
        Ok("cargo build --release --offline -p auvms-control --benches".into())
    );
}
