//! The text of the figures of a recorded trial (the time course, the video's plot panels
//! and the camera view's legend) is drawn with the bundled font, DejaVu Sans, glyph by
//! glyph: every character must have a glyph of its own there, and none may be a
//! combining mark (the belief's x̂, x + U+0302, drew the circumflex beside the x). The
//! video's plot panels say their quantity and unit on the y axis and time on the x axis.

use rhi::core::fe::{Modality, VisuoTactile};
use rhi::experiment::{Condition, ExperimentConfig, Lab, TrialOptions};
use rhi::sim::experimenter::Synchrony;
use rhi::sim::fake_arm::Side;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Characters of `text` the font cannot draw on their own: no glyph, or a combining mark
/// (U+0300–U+036F, U+1AB0–U+1AFF, U+1DC0–U+1DFF, U+20D0–U+20FF, U+FE20–U+FE2F).
fn undrawable(face: &ttf_parser::Face<'_>, text: &str) -> Vec<char> {
    text.chars()
        .filter(|&c| {
            let combining = matches!(u32::from(c),
                0x300..=0x36F | 0x1AB0..=0x1AFF | 0x1DC0..=0x1DFF | 0x20D0..=0x20FF | 0xFE20..=0xFE2F);
            combining || face.glyph_index(c).is_none()
        })
        .collect()
}

#[test]
fn every_label_of_a_trials_figures_is_drawable_and_the_video_axes_say_their_units() {
    let face = ttf_parser::Face::parse(FONT, 0).unwrap();
    // Sanity of the check itself: the old label is caught, a plain one is not.
    assert_eq!(undrawable(&face, "x\u{302}1 belief"), vec!['\u{302}']);
    assert!(undrawable(&face, "μ1 prior, e_vt, Δχ² ≤ 4, ± −").is_empty());

    let mut config = ExperimentConfig::default();
    config.trial.duration_s = 3.0;
    config.trial.settle_s = 1.0;
    let lab = Lab::new(config).unwrap();
    let condition = Condition {
        distance_cm: 15.0,
        side: Side::Medial,
        modality: Modality::Both,
        synchrony: Synchrony::Synchronous,
        variant: VisuoTactile::Likelihood,
        seed: 1,
        params: Default::default(),
    };
    let outcome = lab
        .run_trial(
            &condition,
            &TrialOptions {
                record: true,
                ..Default::default()
            },
        )
        .unwrap();
    let (t, panels) = rhi::report::scene::time_course_panels(&outcome);
    assert!(!t.is_empty() && !panels.is_empty());
    let mut texts = Vec::new();
    for panel in &panels {
        texts.push(panel.title.clone());
        texts.push(panel.y_label.clone());
        texts.extend(panel.series.iter().map(|s| s.name.clone()));
        let (x, y) = rhi::report::video::video_axis_labels(panel);
        assert_eq!(x, "time (s)");
        // "quantity (unit)": a name, then a unit in parentheses.
        let (quantity, unit) = y
            .strip_suffix(')')
            .and_then(|y| y.rsplit_once(" ("))
            .unwrap_or_else(|| panic!("no unit in {y:?}"));
        assert!(!quantity.is_empty() && !unit.is_empty(), "{y:?}");
        texts.push(y);
    }
    for hidden in [true, false] {
        texts.extend(
            rhi::report::scene::view_legend(hidden)
                .into_iter()
                .map(|(name, _)| name),
        );
    }
    for text in &texts {
        assert!(
            undrawable(&face, text).is_empty(),
            "{text:?}: {:?}",
            undrawable(&face, text)
        );
    }
}
