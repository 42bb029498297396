//! Which runs a controller choice makes, and their labels and file stems.

use auvms_eval::selection::{file_stem, law_of, ControllerChoice, GainSet, RunEntry};

#[test]
fn all_runs_both_gain_sets_of_the_adrc_laws_and_the_baselines_once() {
    let labels: Vec<String> = ControllerChoice::All
        .entries(GainSet::Tuned)
        .iter()
        .map(RunEntry::label)
        .collect();
    assert_eq!(
        labels,
        [
            "fsmadrc (paper gains)",
            "fsmadrc",
            "smadrc (paper gains)",
            "smadrc",
            "ladrc (paper gains)",
            "ladrc",
            "pid",
            "cflc",
            "ctpid"
        ]
    );
    let paper: Vec<String> = ControllerChoice::Paper
        .entries(GainSet::Paper)
        .iter()
        .map(RunEntry::label)
        .collect();
    assert_eq!(paper, ["fsmadrc (paper gains)", "pid", "cflc"]);
}

#[test]
fn a_label_names_its_law_and_a_file_stem_without_spaces() {
    let entry = RunEntry::new("smadrc", GainSet::Paper);
    assert_eq!(law_of(&entry.label()), "smadrc");
    assert_eq!(file_stem(&entry.label()), "smadrc_paper_gains");
    assert_eq!(file_stem("pid"), "pid");
}
