//! Generated garbage against the scene-file parser: the shipped scenes' texts with values
//! replaced by garbage, lines dropped, doubled or unknown, and texts cut short. Every document
//! loads or is refused with a message naming its file; none panics; and every scene that
//! loads renders finite forces everywhere, at any speed.

use crate::common;

use rcube_runtime::render::{render, Scene, SceneState, Vector3};

const GARBAGE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0.0",
    "-1",
    "1e400",
    "\"x\"",
    "\"\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0]",
    "[nan, 0.0, 1.0]",
    "[1e308, 1e308, 1e308]",
    "[0.0, 0.0, 0.0]",
    "{}",
    "true",
    "1979-05-27",
    "[[1, 2, 3]]",
    "[[0, 1, 4000000000]]",
    "18446744073709551615",
    "-9223372036854775808",
    "0x10",
    "1_000",
    "+inf",
];

fn pick<'a>(rng: &mut common::SplitMix64, xs: &[&'a str]) -> &'a str {
    xs[(rng.next_u64() % xs.len() as u64) as usize]
}

fn mutate(text: &str, rng: &mut common::SplitMix64) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.next_u64() % 3 {
        let n = lines.len().max(1);
        let k = (rng.next_u64() % n as u64) as usize;
        match rng.next_u64() % 6 {
            // A value replaced by garbage (most often).
            0..=2 => {
                if let Some(line) = lines.get_mut(k) {
                    if let Some(eq) = line.find('=') {
                        *line = format!("{}= {}", &line[..eq], pick(rng, GARBAGE));
                    }
                }
            }
            3 if k < lines.len() => {
                lines.remove(k);
            }
            4 if k < lines.len() => {
                let l = lines[k].clone();
                lines.insert(k, l);
            }
            _ => lines.insert(k.min(lines.len()), format!("{} = 1.0", pick(rng, &["radius", "stiffness", "kind", "size"]))),
        }
    }
    let mut out = lines.join("\n");
    if rng.next_u64().is_multiple_of(8) {
        // Cut short, on a character boundary.
        let mut cut = (rng.next_u64() % (out.len() as u64 + 1)) as usize;
        while !out.is_char_boundary(cut) {
            cut -= 1;
        }
        out.truncate(cut);
    }
    out
}

#[test]
fn garbage_scene_files_load_or_are_refused_naming_the_file_and_never_render_non_finite() {
    let mut rng = common::SplitMix64(11);
    let (mut loaded, mut refused) = (0, 0);
    for case in 0..3000 {
        let name = Scene::shipped_names()[case % Scene::shipped_names().len()];
        let text = mutate(Scene::shipped_text(name).unwrap(), &mut rng);
        let origin = format!("fuzz/{case}.toml");
        let result = std::panic::catch_unwind(|| Scene::from_toml_str(&text, &origin))
            .unwrap_or_else(|_| panic!("case {case} panicked on:\n{text}"));
        match result {
            Err(e) => {
                refused += 1;
                let msg = e.to_string();
                assert!(msg.starts_with(&origin), "case {case}: the message does not name the file: {msg}\n{text}");
            }
            Ok(scene) => {
                loaded += 1;
                let mut state = SceneState::new(&scene);
                for _ in 0..50 {
                    let x = Vector3::from_fn(|_, _| (rng.unit() - 0.5) * 0.12);
                    let v = Vector3::from_fn(|_, _| (rng.unit() - 0.5) * 4.0);
                    let r = render(&scene, &mut state, x, v, rng.unit());
                    assert!(r.force.iter().all(|f| f.is_finite()), "case {case}: {:?} at {x:?}\n{text}", r.force);
                }
            }
        }
    }
    assert!(loaded > 300 && refused > 1000, "{loaded} loaded, {refused} refused");
}
