//! Who the built-in people are: MakeHuman's macro parameters (sex, age, muscle, weight,
//! proportions, ancestry), a height, a skin tone and clothes, and the macro targets they blend.

/// What a person wears below the waist.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bottoms {
    Trousers,
    /// Knee-length shorts.
    Shorts,
    /// MakeHuman's skirt helper over bare (or stockinged) legs.
    Skirt,
}

/// One built-in person. Macro values are MakeHuman's, 0..1 (0.5 is average).
#[derive(Clone, Copy, Debug)]
pub struct Persona {
    pub name: &'static str,
    /// 0 female, 1 male.
    pub gender: f32,
    pub age_years: f32,
    pub muscle: f32,
    pub weight: f32,
    pub proportions: f32,
    /// Ancestry shares for MakeHuman's African, Asian and Caucasian shape targets.
    pub ancestry: [f32; 3],
    /// Standing height, metres (top of the head; the hair adds a little).
    pub height: f32,
    /// sRGB colours.
    pub skin: [f32; 3],
    pub top: [f32; 3],
    pub bottoms_colour: [f32; 3],
    pub shoes: [f32; 3],
    /// `None`: no hair shell (bald).
    pub hair: Option<[f32; 3]>,
    /// MakeHuman's long hair helper as it is; else cut short above the ears and nape.
    pub long_hair: bool,
    pub long_sleeves: bool,
    pub bottoms: Bottoms,
}

const fn rgb(hex: u32) -> [f32; 3] {
    [
        ((hex >> 16) & 0xff) as f32 / 255.0,
        ((hex >> 8) & 0xff) as f32 / 255.0,
        (hex & 0xff) as f32 / 255.0,
    ]
}

// Skin tones from light to deep (sRGB), roughly spanning the Fitzpatrick scale.
const SKIN: [[f32; 3]; 6] = [
    rgb(0xf1d3c0),
    rgb(0xe0b497),
    rgb(0xc68d6a),
    rgb(0xa36d4c),
    rgb(0x7a4b31),
    rgb(0x4e2f1f),
];

/// The twelve built-in people: women and men, teenagers to elderly, 1.50-1.95 m, slim to heavy,
/// every skin tone, all clothed.
pub const PEOPLE: [Persona; 12] = [
    Persona {
        name: "woman_28",
        gender: 0.0,
        age_years: 28.0,
        muscle: 0.5,
        weight: 0.5,
        proportions: 0.7,
        ancestry: [0.1, 0.1, 0.8],
        height: 1.66,
        skin: SKIN[1],
        top: rgb(0x9a3b3b),
        bottoms_colour: rgb(0x2b3346),
        shoes: rgb(0x2a2522),
        hair: Some(rgb(0x5a3a22)),
        long_hair: true,
        long_sleeves: false,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "man_35",
        gender: 1.0,
        age_years: 35.0,
        muscle: 0.6,
        weight: 0.5,
        proportions: 0.6,
        ancestry: [0.85, 0.05, 0.1],
        height: 1.81,
        skin: SKIN[4],
        top: rgb(0xd8d4c8),
        bottoms_colour: rgb(0x3b4a5e),
        shoes: rgb(0x1c1c1c),
        hair: Some(rgb(0x151210)),
        long_hair: false,
        long_sleeves: true,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "girl_15",
        gender: 0.0,
        age_years: 15.0,
        muscle: 0.45,
        weight: 0.35,
        proportions: 0.6,
        ancestry: [0.05, 0.85, 0.1],
        height: 1.58,
        skin: SKIN[1],
        top: rgb(0xe3c16f),
        bottoms_colour: rgb(0x4a5f8a),
        shoes: rgb(0xe8e8e8),
        hair: Some(rgb(0x0f0d0c)),
        long_hair: true,
        long_sleeves: false,
        bottoms: Bottoms::Skirt,
    },
    Persona {
        name: "boy_16",
        gender: 1.0,
        age_years: 16.0,
        muscle: 0.5,
        weight: 0.3,
        proportions: 0.55,
        ancestry: [0.3, 0.1, 0.6],
        height: 1.73,
        skin: SKIN[2],
        top: rgb(0x2f5d3a),
        bottoms_colour: rgb(0x6b6256),
        shoes: rgb(0x8c2f2f),
        hair: Some(rgb(0x2e1f14)),
        long_hair: false,
        long_sleeves: false,
        bottoms: Bottoms::Shorts,
    },
    Persona {
        name: "woman_76",
        gender: 0.0,
        age_years: 76.0,
        muscle: 0.35,
        weight: 0.75,
        proportions: 0.4,
        ancestry: [0.05, 0.05, 0.9],
        height: 1.54,
        skin: SKIN[0],
        top: rgb(0x6d5a7a),
        bottoms_colour: rgb(0x3a3634),
        shoes: rgb(0x3b2a20),
        hair: Some(rgb(0xc9c5be)),
        long_hair: false,
        long_sleeves: true,
        bottoms: Bottoms::Skirt,
    },
    Persona {
        name: "man_80",
        gender: 1.0,
        age_years: 80.0,
        muscle: 0.3,
        weight: 0.35,
        proportions: 0.4,
        ancestry: [0.1, 0.6, 0.3],
        height: 1.69,
        skin: SKIN[2],
        top: rgb(0x8b7d62),
        bottoms_colour: rgb(0x4b4740),
        shoes: rgb(0x24201c),
        hair: Some(rgb(0xd9d6d0)),
        long_hair: false,
        long_sleeves: true,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "man_47",
        gender: 1.0,
        age_years: 47.0,
        muscle: 0.45,
        weight: 0.95,
        proportions: 0.45,
        ancestry: [0.1, 0.05, 0.85],
        height: 1.88,
        skin: SKIN[1],
        top: rgb(0x33465c),
        bottoms_colour: rgb(0x2a2a2d),
        shoes: rgb(0x17130f),
        hair: None,
        long_hair: false,
        long_sleeves: false,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "woman_41",
        gender: 0.0,
        age_years: 41.0,
        muscle: 0.5,
        weight: 0.85,
        proportions: 0.5,
        ancestry: [0.7, 0.05, 0.25],
        height: 1.71,
        skin: SKIN[5],
        top: rgb(0xc9703a),
        bottoms_colour: rgb(0x222630),
        shoes: rgb(0x2a1d16),
        hair: Some(rgb(0x0d0b0a)),
        long_hair: true,
        long_sleeves: true,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "man_25",
        gender: 1.0,
        age_years: 25.0,
        muscle: 0.9,
        weight: 0.6,
        proportions: 0.8,
        ancestry: [0.5, 0.1, 0.4],
        height: 1.95,
        skin: SKIN[3],
        top: rgb(0x8a8f96),
        bottoms_colour: rgb(0x1d2a44),
        shoes: rgb(0xdedede),
        hair: Some(rgb(0x1a1410)),
        long_hair: false,
        long_sleeves: false,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "woman_22",
        gender: 0.0,
        age_years: 22.0,
        muscle: 0.45,
        weight: 0.25,
        proportions: 0.75,
        ancestry: [0.0, 0.9, 0.1],
        height: 1.50,
        skin: SKIN[0],
        top: rgb(0xe8e4da),
        bottoms_colour: rgb(0x7a2e3d),
        shoes: rgb(0x1e1e1e),
        hair: Some(rgb(0x201812)),
        long_hair: true,
        long_sleeves: false,
        bottoms: Bottoms::Skirt,
    },
    Persona {
        name: "man_61",
        gender: 1.0,
        age_years: 61.0,
        muscle: 0.5,
        weight: 0.65,
        proportions: 0.5,
        ancestry: [0.2, 0.2, 0.6],
        height: 1.76,
        skin: SKIN[3],
        top: rgb(0x5b3f2e),
        bottoms_colour: rgb(0x8d8574),
        shoes: rgb(0x3a2a1e),
        hair: Some(rgb(0x6e6a64)),
        long_hair: false,
        long_sleeves: true,
        bottoms: Bottoms::Trousers,
    },
    Persona {
        name: "woman_55",
        gender: 0.0,
        age_years: 55.0,
        muscle: 0.4,
        weight: 0.55,
        proportions: 0.55,
        ancestry: [0.1, 0.3, 0.6],
        height: 1.62,
        skin: SKIN[2],
        top: rgb(0x3f6f78),
        bottoms_colour: rgb(0x2f2a2a),
        shoes: rgb(0x4a3024),
        hair: Some(rgb(0x3d2b1c)),
        long_hair: false,
        long_sleeves: true,
        bottoms: Bottoms::Trousers,
    },
];

/// MakeHuman's age slider from years: 1 -> 0, 11 -> 0.1875, 25 -> 0.5, 90 -> 1.
pub fn age_value(years: f32) -> f32 {
    if years < 11.0 {
        0.1875 * (years - 1.0).max(0.0) / 10.0
    } else if years < 25.0 {
        0.1875 + 0.3125 * (years - 11.0) / 14.0
    } else {
        (0.5 + 0.5 * (years - 25.0) / 65.0).min(1.0)
    }
}

/// Weights of a slider's variations, linear between anchors `at` (increasing).
fn between(value: f32, at: &[f32]) -> Vec<f32> {
    let mut w = vec![0.0; at.len()];
    let v = value.clamp(at[0], at[at.len() - 1]);
    for i in 0..at.len() - 1 {
        if v <= at[i + 1] {
            let t = (v - at[i]) / (at[i + 1] - at[i]);
            w[i] = 1.0 - t;
            w[i + 1] = t;
            break;
        }
    }
    w
}

/// The macro targets (paths under `targets/macrodetails/`, without `.target.gz`) a persona
/// blends, with their weights, in a fixed order. MakeHuman's scheme: the "universal" body
/// targets by sex x age x muscle x weight, the ancestry targets by ancestry x sex x age, and the
/// proportions targets on top of sex x age x muscle x weight. (Height is not a target here: the
/// blended body is scaled to the persona's height.)
pub fn macro_targets(p: &Persona) -> Vec<(String, f32)> {
    let genders = [("female", 1.0 - p.gender), ("male", p.gender)];
    let ages: Vec<(&str, f32)> = ["baby", "child", "young", "old"]
        .into_iter()
        .zip(between(age_value(p.age_years), &[0.0, 0.1875, 0.5, 1.0]))
        .collect();
    let muscles: Vec<(&str, f32)> = ["minmuscle", "averagemuscle", "maxmuscle"]
        .into_iter()
        .zip(between(p.muscle, &[0.0, 0.5, 1.0]))
        .collect();
    let weights: Vec<(&str, f32)> = ["minweight", "averageweight", "maxweight"]
        .into_iter()
        .zip(between(p.weight, &[0.0, 0.5, 1.0]))
        .collect();
    let sum: f32 = p.ancestry.iter().sum();
    let races = ["african", "asian", "caucasian"]
        .into_iter()
        .zip(p.ancestry.map(|a| a / sum.max(1e-6)));
    let proportions = if p.proportions >= 0.5 {
        ("idealproportions", 2.0 * (p.proportions - 0.5))
    } else {
        ("uncommonproportions", 2.0 * (0.5 - p.proportions))
    };

    let mut out = Vec::new();
    let mut push = |name: String, w: f32| {
        if w > 1e-4 {
            out.push((name, w));
        }
    };
    for (race, rw) in races {
        for &(g, gw) in &genders {
            for &(a, aw) in &ages {
                push(format!("{race}-{g}-{a}"), rw * gw * aw);
            }
        }
    }
    for &(g, gw) in &genders {
        for &(a, aw) in &ages {
            for &(m, mw) in &muscles {
                for &(wt, ww) in &weights {
                    let base = gw * aw * mw * ww;
                    push(format!("universal-{g}-{a}-{m}-{wt}"), base);
                    // No proportions targets exist for babies.
                    if a != "baby" {
                        push(
                            format!("proportions/{g}-{a}-{m}-{wt}-{}", proportions.0),
                            base * proportions.1,
                        );
                    }
                }
            }
        }
    }
    out
}

/// sRGB to linear (glTF colour factors are linear).
pub fn linear(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| {
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ages_map_to_makehumans_slider() {
        assert_eq!(age_value(1.0), 0.0);
        assert!((age_value(11.0) - 0.1875).abs() < 1e-6);
        assert!((age_value(25.0) - 0.5).abs() < 1e-6);
        assert!((age_value(90.0) - 1.0).abs() < 1e-6);
        assert!(age_value(16.0) > 0.1875 && age_value(16.0) < 0.5);
    }

    #[test]
    fn slider_weights_are_a_partition_of_one() {
        for p in &PEOPLE {
            let t = macro_targets(p);
            let universal: f32 = t
                .iter()
                .filter(|(n, _)| n.starts_with("universal"))
                .map(|(_, w)| w)
                .sum();
            let race: f32 = t
                .iter()
                .filter(|(n, _)| !n.contains('/') && !n.starts_with("universal"))
                .map(|(_, w)| w)
                .sum();
            assert!((universal - 1.0).abs() < 1e-3, "{}: {universal}", p.name);
            assert!((race - 1.0).abs() < 1e-3, "{}: {race}", p.name);
        }
        // A 28-year-old woman of average build is the young female average target only.
        let t = macro_targets(&PEOPLE[0]);
        let young: f32 = t
            .iter()
            .filter(|(n, _)| n == "universal-female-young-averagemuscle-averageweight")
            .map(|(_, w)| w)
            .sum();
        assert!(young > 0.9, "{t:?}");
    }

    #[test]
    fn the_people_span_what_the_issue_asks() {
        let h: Vec<f32> = PEOPLE.iter().map(|p| p.height).collect();
        assert!(h.iter().cloned().fold(9.0, f32::min) <= 1.50);
        assert!(h.iter().cloned().fold(0.0, f32::max) >= 1.95);
        assert!(PEOPLE.iter().any(|p| p.age_years < 18.0));
        assert!(PEOPLE.iter().any(|p| p.age_years > 70.0));
        assert!(PEOPLE.iter().filter(|p| p.gender < 0.5).count() >= 5);
        assert!(PEOPLE.iter().filter(|p| p.gender > 0.5).count() >= 5);
        assert!(PEOPLE.iter().any(|p| p.weight < 0.3) && PEOPLE.iter().any(|p| p.weight > 0.9));
        for tone in SKIN {
            assert!(PEOPLE.iter().any(|p| p.skin == tone), "{tone:?} unused");
        }
    }
}
