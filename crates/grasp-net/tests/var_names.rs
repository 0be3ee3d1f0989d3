//! Checkpoint keys are part of the contract: they must not change by accident.
use grasp_net::{build, AngleHead, NetConfig};
use tch::{nn, Device};

fn names(cfg: &NetConfig) -> Vec<String> {
    let vs = nn::VarStore::new(Device::Cpu);
    let _net = build(&vs.root(), cfg);
    let mut v: Vec<String> = vs.variables().into_keys().collect();
    v.sort();
    v
}

fn bn(prefix: &str) -> Vec<String> {
    ["bias", "running_mean", "running_var", "weight"].iter().map(|s| format!("{prefix}.{s}")).collect()
}

fn wb(prefix: &str) -> Vec<String> {
    vec![format!("{prefix}.bias"), format!("{prefix}.weight")]
}

#[test]
fn paper_net_variable_names() {
    let cfg = NetConfig { base_channels: 8, angle_bins: 4, ..NetConfig::paper(1) };
    let mut expected: Vec<String> = Vec::new();
    for layer in ["stem", "down1", "down2"] {
        expected.push(format!("{layer}.conv.weight"));
        expected.extend(bn(&format!("{layer}.bn")));
    }
    for i in 1..=5 {
        let r = format!("res{i}");
        expected.push(format!("{r}.conv1.weight"));
        expected.extend(bn(&format!("{r}.bn1")));
        expected.push(format!("{r}.conv2.weight"));
        expected.extend(bn(&format!("{r}.bn2")));
    }
    expected.extend(wb("res5.conv2.offset"));
    for s in 1..=3 {
        let st = format!("stage{s}");
        for part in ["attn", "fc1", "fc2", "local", "out"] {
            expected.extend(wb(&format!("{st}.gfab.{part}")));
        }
        for part in ["dense1", "dense2", "dense3", "fuse"] {
            expected.extend(wb(&format!("{st}.lfeb.{part}")));
        }
        for part in ["quality", "angle", "width"] {
            expected.extend(wb(&format!("{st}.head.{part}")));
        }
    }
    for u in ["up1", "up2"] {
        expected.push(format!("{u}.conv.weight"));
        expected.extend(bn(&format!("{u}.bn")));
    }
    expected.sort();
    assert_eq!(names(&cfg), expected);

    // Ablations drop or swap exactly their parts.
    let no_deform = names(&NetConfig { deformable: false, ..cfg.clone() });
    assert!(!no_deform.iter().any(|n| n.contains("offset")));
    assert_eq!(no_deform.len(), expected.len() - 2);
    let modulated = names(&NetConfig { modulated: true, ..cfg.clone() });
    assert!(modulated.contains(&"res5.conv2.mask.weight".to_string()));
    let single = names(&NetConfig { multi_scale: false, ..cfg.clone() });
    assert!(single.iter().filter(|n| n.contains(".head.")).all(|n| n.starts_with("stage3.")));
    let cossin = names(&NetConfig { angle_head_override: Some(AngleHead::CosSin), ..cfg.clone() });
    let mut swapped: Vec<String> = expected.iter().filter(|n| !n.contains(".head.angle.")).cloned().collect();
    for s in 1..=3 {
        swapped.extend(wb(&format!("stage{s}.head.cos")));
        swapped.extend(wb(&format!("stage{s}.head.sin")));
    }
    swapped.sort();
    assert_eq!(cossin, swapped, "the cos/sin head swaps each head's angle conv for two");
    let tail = names(&NetConfig { tail: true, ..cfg.clone() });
    let mut with_tail = expected.clone();
    with_tail.extend(wb("stage3.tail"));
    with_tail.sort();
    assert_eq!(tail, with_tail, "the tail is one conv before the full-size head");
    let no_glff = names(&NetConfig { glff: false, ..cfg });
    let kept: Vec<&String> = expected.iter().filter(|n| !n.contains("gfab") && !n.contains("lfeb")).collect();
    assert_eq!(no_glff.iter().collect::<Vec<_>>(), kept, "without GLFF only its modules go");
}

/// The official `grconvnet3.py` state-dict keys, `num_batches_tracked` aside.
#[test]
fn grconvnet_variable_names_match_the_official_code() {
    let mut expected: Vec<String> = Vec::new();
    for i in 1..=3 {
        expected.extend(wb(&format!("conv{i}")));
        expected.extend(bn(&format!("bn{i}")));
    }
    for i in 1..=5 {
        for j in 1..=2 {
            expected.extend(wb(&format!("res{i}.conv{j}")));
            expected.extend(bn(&format!("res{i}.bn{j}")));
        }
    }
    for i in 4..=5 {
        expected.extend(wb(&format!("conv{i}")));
        expected.extend(bn(&format!("bn{i}")));
    }
    expected.extend(wb("conv6"));
    for h in ["pos_output", "cos_output", "sin_output", "width_output"] {
        expected.extend(wb(h));
    }
    expected.sort();
    assert_eq!(names(&NetConfig::grconvnet(4)), expected);
    let classes =
        names(&NetConfig { angle_head_override: Some(AngleHead::Classes), ..NetConfig::grconvnet(4) });
    let mut swapped: Vec<String> = expected
        .into_iter()
        .filter(|n| !n.starts_with("cos_output") && !n.starts_with("sin_output"))
        .collect();
    swapped.extend(wb("angle_output"));
    swapped.sort();
    assert_eq!(classes, swapped, "the class head swaps cos/sin for one K-map conv");
}
