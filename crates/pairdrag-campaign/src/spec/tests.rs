use super::*;
use pairdrag_core::rng::hash_words;
use std::collections::{BTreeSet, HashMap};

fn campaign(text: &str) -> Campaign {
    Campaign::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn reject(text: &str) -> CampaignError {
    match Campaign::from_toml(text, "test.toml") {
        Ok(c) => panic!(
            "accepted: {:?}",
            c.runs().iter().map(|r| &r.id).collect::<Vec<_>>()
        ),
        Err(e) => e,
    }
}

const HEAD: &str = "name = \"t\"\nreplicas = 2\nseed = 7\n";

/// A stress-controlled grid puts `shear_stress=` where rate control has `pe=`; giving a
/// Péclet number as well is refused with the key named.
#[test]
fn stress_controlled_grid() {
    let c = campaign(&format!(
        "{HEAD}[grid]\nshear_stress = [150.0, 2000.0]\nn = [100]\n"
    ));
    let runs = c.expand();
    assert_eq!(runs.len(), 4);
    assert_eq!(runs[0].id, "phi=0.54/shear_stress=150/n=100/rep=0");
    assert_eq!(runs[3].id, "phi=0.54/shear_stress=2000/n=100/rep=1");
    assert!(runs.iter().all(|r| r.config.flow.pe.is_none()));
    assert_eq!(runs[2].config.flow.shear_stress, Some(2000.0));
    let e = reject(&format!(
        "{HEAD}[grid]\nshear_stress = [150.0]\n[base.flow]\npe = 100.0\n"
    ));
    assert!(e.to_string().contains("shear_stress"), "{e}");
}

#[test]
fn expansion_order_and_count() {
    let c = campaign(&format!(
        "{HEAD}[grid]\npe = [100, 1000, 3000]\nphi = [0.5, 0.54]\n"
    ));
    let runs = c.expand();
    assert_eq!(runs.len(), 12);
    let keys: Vec<&str> = c.axes.iter().map(|a| a.key.as_str()).collect();
    assert_eq!(keys, ["system.phi", "flow.pe"]);
    let got: Vec<(f64, f64, u32)> = runs
        .iter()
        .map(|r| (r.config.system.phi, r.config.flow.pe.unwrap(), r.replica))
        .collect();
    let mut want = Vec::new();
    for phi in [0.5, 0.54] {
        for pe in [100.0, 1000.0, 3000.0] {
            for rep in 0..2 {
                want.push((phi, pe, rep));
            }
        }
    }
    assert_eq!(got, want);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r.index, i);
        assert_eq!(r.config.system.seed, r.seed);
    }
    assert_eq!(
        runs[3].grid_point,
        vec![
            ("system.phi".to_string(), "0.5".to_string()),
            ("flow.pe".to_string(), "1000".to_string())
        ]
    );
}

#[test]
fn other_keys_sort_after_phi_pe_n() {
    let c = campaign(&format!(
        "{HEAD}[grid]\n\"run.strain\" = [2.0, 3.0]\n\"model.spring_k\" = [1e5]\nn = [200]\n\
         \"flow.pe\" = [1000]\n"
    ));
    let keys: Vec<&str> = c.axes.iter().map(|a| a.key.as_str()).collect();
    assert_eq!(
        keys,
        ["flow.pe", "system.n", "model.spring_k", "run.strain"]
    );
    let ids: Vec<&str> = c.runs().iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "phi=0.54/pe=1000/n=200/spring_k=100000/strain=2/rep=0",
            "phi=0.54/pe=1000/n=200/spring_k=100000/strain=2/rep=1",
            "phi=0.54/pe=1000/n=200/spring_k=100000/strain=3/rep=0",
            "phi=0.54/pe=1000/n=200/spring_k=100000/strain=3/rep=1",
        ]
    );
    assert_eq!(c.runs()[2].config.run.strain, 3.0);
}

#[test]
fn folder_names_are_hive_style() {
    let c = campaign("name = \"q\"\nreplicas = 1\nseed = 1\n[grid]\npe = [1000]\n");
    let r = &c.runs()[0];
    assert_eq!(r.id, "phi=0.54/pe=1000/n=200/rep=0");
    assert_eq!(
        r.folder,
        Path::new("phi=0.54")
            .join("pe=1000")
            .join("n=200")
            .join("rep=0")
    );
    // no grid at all: one point, still phi/pe/n from the base
    let c = campaign("name = \"q\"\nreplicas = 1\nseed = 1\n[base]\nsystem.n = 300\n");
    assert_eq!(c.runs()[0].id, "phi=0.54/pe=1000/n=300/rep=0");
    // strings and booleans
    let c = campaign(
        "name = \"q\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.law\" = [\"coated\", \
         \"hard_sphere\"]\n\"model.brownian\" = [false]\n",
    );
    assert_eq!(
        c.runs()[1].id,
        "phi=0.54/pe=1000/n=200/brownian=false/law=hard_sphere/rep=0"
    );
}

#[test]
fn seeds_are_stable_under_grid_growth() {
    let a = campaign(&format!("{HEAD}[grid]\npe = [100, 1000]\n"));
    let b = campaign(&format!("{HEAD}[grid]\npe = [100, 300, 1000]\n"));
    let seeds_b: HashMap<&str, u64> = b.runs().iter().map(|r| (r.id.as_str(), r.seed)).collect();
    for r in a.runs() {
        assert_eq!(seeds_b[r.id.as_str()], r.seed, "{}", r.id);
    }
    let all: BTreeSet<u64> = b.runs().iter().map(|r| r.seed).collect();
    assert_eq!(all.len(), b.len(), "every run has its own seed");
    assert_ne!(a.runs()[0].seed, a.runs()[1].seed, "replicas differ");
    assert_eq!(
        a.runs()[0].seed,
        hash_words(&[7, fnv1a64(b"phi=0.54/pe=100/n=200/rep=0")])
    );
    // another campaign seed changes every run seed
    let c = campaign("name = \"t\"\nreplicas = 2\nseed = 8\n[grid]\npe = [100, 1000]\n");
    assert_ne!(a.runs()[0].seed, c.runs()[0].seed);
}

#[test]
fn fnv1a64_known_values() {
    assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
}

#[test]
fn rejections_name_the_key() {
    let cases: &[(&str, &str)] = &[
        ("name = \"t\"\nreplicas = 1\nseed = 1\nfoo = 1\n", "foo"),
        ("name = \"t\"\nreplicas = 0\nseed = 1\n", "replicas"),
        ("name = \"t\"\nreplicas = 1\nseed = -1\n", "seed"),
        ("name = \"a/b\"\nreplicas = 1\nseed = 1\n", "name"),
        ("name = \"\"\nreplicas = 1\nseed = 1\n", "name"),
        ("replicas = 1\nseed = 1\n", "name"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = []\n", "grid.pe"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nfoo = [1]\n", "grid.foo"),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.nonexistent\" = [1]\n",
            "grid.\"model.nonexistent\"",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"nosection.x\" = [1]\n",
            "grid.\"nosection.x\"",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.cutoff.x\" = [1]\n",
            "grid.\"model.cutoff.x\"",
        ),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nmodel = [1]\n", "grid.model"),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.x\" = [1]\n",
            "grid.\"model.x\"",
        ),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nseed = [1, 2]\n", "grid.seed"),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"system.seed\" = [1]\n",
            "grid.\"system.seed\"",
        ),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = 100\n", "grid.pe"),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, [1]]\n",
            "grid.pe[1]",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, {a = 1}]\n",
            "grid.pe[1]",
        ),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [200, 0.5]\n", "grid.n[1]"),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, 100.0]\n",
            "grid.pe[1]",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nphi = [0.5]\n\"system.phi\" = [0.4]\n",
            "grid.",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, -1, 1000]\n",
            "grid.pe[1]",
        ),
        (
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.coat_thickness\" = [0.01, 0.2]\n",
            "grid.\"model.coat_thickness\"[1]",
        ),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [2]\n", "grid.n[0]"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nsystem.phii = 0.5\n", "base.system.phii"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nfoo.x = 0.5\n", "base.foo.x"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nflow.pe = \"x\"\n", "base.flow.pe"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nmodel.cutoff = 5.0\n", "base.model.cutoff"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nsystem.seed = 3\n", "base.system.seed"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nrun.strain = 0.5\n", "base.run.warmup_strain"),
        ("name = \"t\"\nreplicas = 1\nseed = 1\n[base\n", "toml"),
    ];
    for (text, key) in cases {
        let e = reject(text);
        let k = e.key().unwrap();
        assert!(k.starts_with(key), "{text:?}: expected key {key}, got {e}");
        let shown = e.to_string();
        assert!(shown.starts_with("test.toml: "), "{shown}");
    }
}

#[test]
fn out_of_range_grid_value_names_grid_and_config_key() {
    let e = reject(&format!("{HEAD}[grid]\nphi = [0.54, 0.7]\npe = [100]\n"));
    assert_eq!(e.key(), Some("grid.phi[1]"));
    let s = e.to_string();
    assert!(s.contains("system.phi") && s.contains("0.7"), "{s}");
    // a bad combination blamed on a base key names the grid point
    let e = reject(&format!(
        "{HEAD}[grid]\n\"model.cutoff\" = [0.25, 0.01]\n[base]\n\
         model.law = \"hard_sphere\"\nmodel.hs_spring_range = 0.02\n"
    ));
    assert_eq!(e.key(), Some("base.model.hs_spring_range"));
    assert!(e.to_string().contains("model.cutoff=0.01"), "{e}");
    // a key of the other pair law, in the base or on the grid
    let e = reject(&format!("{HEAD}[base]\nmodel.hs_spring_k = 1e6\n"));
    assert_eq!(e.key(), Some("base.model.hs_spring_k"));
    assert!(
        e.to_string().contains("set model.law = \"hard_sphere\""),
        "{e}"
    );
    let e = reject(&format!(
        "{HEAD}[grid]\n\"model.spring_k\" = [1e5]\n[base]\nmodel.law = \"hard_sphere\"\n"
    ));
    assert_eq!(e.key(), Some("grid.\"model.spring_k\"[0]"));
    assert!(e.to_string().contains("a key of law = \"coated\""), "{e}");
}

#[test]
fn unknown_top_level_key_message_lists_allowed() {
    let e = reject("name = \"t\"\nreplicas = 1\nseed = 1\nreplica = 2\n");
    assert_eq!(e.key(), Some("replica"));
    assert!(e.to_string().contains("replicas"), "{e}");
}

#[test]
fn shard_parsing_and_union() {
    assert_eq!("1/4".parse::<Shard>().unwrap(), Shard { k: 1, n: 4 });
    assert_eq!("0/1".parse::<Shard>().unwrap(), Shard::ALL);
    for bad in ["4/4", "5/4", "0/0", "1", "a/2", "1/b", "-1/2", ""] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
    assert_eq!(Shard { k: 2, n: 3 }.to_string(), "2/3");
    let c = campaign(&format!(
        "{HEAD}[grid]\npe = [100, 1000, 3000]\nphi = [0.5, 0.54]\n"
    ));
    for n in 1..=5 {
        let mut seen = vec![0usize; c.len()];
        for k in 0..n {
            let s: Shard = format!("{k}/{n}").parse().unwrap();
            for r in c.runs().iter().filter(|r| s.contains(r.index)) {
                seen[r.index] += 1;
            }
        }
        assert!(seen.iter().all(|&x| x == 1), "n = {n}: {seen:?}");
    }
}

#[test]
fn canonical_text_ignores_formatting() {
    let a = "# quick\nname = \"t\"\nreplicas = 2\nseed = 7\n\n[grid]\nphi = [0.54]\n\
             pe = [100, 1000]\n\n[base]\nrun.strain = 2.0\nmodel.spring_k = 1e5\n";
    let b = "seed=7\nreplicas=2\nname=\"t\"   # same campaign\n[base.model]\nspring_k = 1e5\n\
             [base.run]\nstrain = 2.0\n[grid]\npe = [ 100,\n 1000 ]\n\"system.phi\" = [0.54]\n";
    let ca = campaign(a);
    let cb = campaign(b);
    assert_eq!(ca.canonical_text(), cb.canonical_text());
    let c = campaign(&a.replace("seed = 7", "seed = 8"));
    assert_ne!(ca.canonical_text(), c.canonical_text());
    let d = campaign(&a.replace("pe = [100, 1000]", "pe = [100, 1000, 3000]"));
    assert_ne!(ca.canonical_text(), d.canonical_text());
    // reading back without validation gives the same text
    let f = CampaignFile::from_toml(b, "copy.toml").unwrap();
    assert_eq!(f.canonical_text(), ca.canonical_text());
}

#[test]
fn load_resolves_init_against_the_campaign_folder() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("x,y,z\n");
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                csv.push_str(&format!(
                    "{},{},{}\n",
                    2.0 * i as f64,
                    2.0 * j as f64,
                    2.0 * k as f64
                ));
            }
        }
    }
    std::fs::write(dir.path().join("start.csv"), csv).unwrap();
    let path = dir.path().join("c.toml");
    std::fs::write(
        &path,
        "name = \"init\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10]\n[base]\n\
         system.init = \"start.csv\"\nsystem.box = [6.0, 6.0, 6.0]\n",
    )
    .unwrap();
    let c = Campaign::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let r = &c.runs()[0];
    assert_eq!(
        r.config.system.init.as_deref(),
        Some(dir.path().join("start.csv").to_string_lossy().as_ref())
    );
    assert_eq!(r.particles, 27);
    let phi = 27.0 * std::f64::consts::PI / (6.0 * 216.0);
    assert_eq!(
        r.id,
        format!("phi={}/pe=10/n=27/rep=0", (phi * 1e6).round() / 1e6)
    );
    // a missing file is an error before anything runs
    std::fs::remove_file(dir.path().join("start.csv")).unwrap();
    let e = Campaign::load(&path).unwrap_err();
    assert_eq!(e.key(), Some("base.system.init"), "{e}");
    let e = Campaign::load(&dir.path().join("absent.toml")).unwrap_err();
    assert!(e.to_string().contains("absent.toml"), "{e}");
}
