//! The 0-D + cable heart for a few clinical variants of [`Physiology`]
//! (docs/heart.md §11): eight beats each, the last beat's figures.
//!
//! Run: `cargo run --release -p sph-heart --example heart_physiology`

use sph_heart::HeartModel;
use sph_heart::physiology::Physiology;

fn main() -> Result<(), sph_heart::HeartError> {
    let default = Physiology::default();
    let mut weak = default;
    weak.circulation.emax = 1.15;
    let mut variants = vec![
        ("default (75 bpm)", default),
        ("tachycardia (120 bpm)", Physiology::at_rate(120.0)),
        ("weak ventricle (Emax 1.15)", weak),
    ];
    if std::env::args().any(|a| a == "--corners") {
        let p = default;
        let mut v = |name: &'static str, f: &dyn Fn(&mut Physiology)| {
            let mut x = p;
            f(&mut x);
            variants.push((name, x));
        };
        v("rate 50", &|x| x.rate = 50.0);
        v("rate 150", &|x| x.rate = 150.0);
        v("emax 1.0", &|x| x.circulation.emax = 1.0);
        v("emax 3.5", &|x| x.circulation.emax = 3.5);
        v("emax 3.5 rate 150", &|x| {
            x.circulation.emax = 3.5;
            x.rate = 150.0
        });
        v("emin 0.15", &|x| x.circulation.emin = 0.15);
        v("v0 5", &|x| x.circulation.v0 = 5.0);
        v("v0 20 pla 5", &|x| {
            x.circulation.v0 = 20.0;
            x.circulation.p_la = 5.0
        });
        v("p_la 5", &|x| x.circulation.p_la = 5.0);
        v("r_mv 0.05", &|x| x.circulation.r_mv = 0.05);
        v("r_av 0.05", &|x| x.circulation.r_av = 0.05);
        v("r_mv r_av 0.002", &|x| {
            x.circulation.r_mv = 0.002;
            x.circulation.r_av = 0.002
        });
        v("z_c 0.02", &|x| x.circulation.z_c = 0.02);
        v("z_c 0.1", &|x| x.circulation.z_c = 0.1);
        v("r_p 0.6", &|x| x.circulation.r_p = 0.6);
        v("r_p 2.0", &|x| x.circulation.r_p = 2.0);
        v("C 1.0", &|x| x.circulation.compliance = 1.0);
        v("C 3.0", &|x| x.circulation.compliance = 3.0);
        v("a 0.6", &|x| x.electro.a = 0.6);
        v("a 0.8", &|x| x.electro.a = 0.8);
        v("b 0.7", &|x| x.electro.b = 0.7);
        v("b 0.9", &|x| x.electro.b = 0.9);
        v("eps 0.06", &|x| x.electro.epsilon = 0.06);
        v("eps 0.1", &|x| x.electro.epsilon = 0.1);
        v("a .8 b .9 eps .1", &|x| {
            x.electro.a = 0.8;
            x.electro.b = 0.9;
            x.electro.epsilon = 0.1
        });
        v("a .6 b .7 eps .06", &|x| {
            x.electro.a = 0.6;
            x.electro.b = 0.7;
            x.electro.epsilon = 0.06
        });
        v("cv 0.3", &|x| x.electro.conduction_velocity = 0.3);
        v("cv 1.0", &|x| x.electro.conduction_velocity = 1.0);
        v("cv 0.3 rate 150", &|x| {
            x.electro.conduction_velocity = 0.3;
            x.rate = 150.0
        });
        v("tau 15", &|x| {
            x.electro.tau1 = 15.0;
            x.electro.tau2 = 15.0
        });
        v("tau 60", &|x| {
            x.electro.tau1 = 60.0;
            x.electro.tau2 = 60.0
        });
        v("tau 60 rate 150", &|x| {
            x.electro.tau1 = 60.0;
            x.electro.tau2 = 60.0;
            x.rate = 150.0
        });
        v("length 70", &|x| x.geometry.length = 70.0);
        v("length 90", &|x| x.geometry.length = 90.0);
        v("diameter 50 pla 5", &|x| {
            x.geometry.diameter = 50.0;
            x.circulation.p_la = 5.0
        });
        v("diameter 60", &|x| x.geometry.diameter = 60.0);
        v("diameter 60 emax 3.5", &|x| {
            x.geometry.diameter = 60.0;
            x.circulation.emax = 3.5
        });
    }
    println!(
        "{:<28} {:>6} {:>6} {:>6} {:>6} {:>5} {:>7} {:>7} {:>5} {:>5} {:>7} {:>6}",
        "variant", "HR", "EDV", "ESV", "SV", "EF", "Pao_s", "Pao_d", "CO", "1:1", "hinge", "SW"
    );
    for (name, physiology) in variants {
        let parameters = match physiology.parameters() {
            Ok(p) => p,
            Err(e) => {
                println!("{name:<28} refused: {e}");
                continue;
            }
        };
        let mut heart = HeartModel::new(parameters)?;
        heart.run_beats(8);
        let beats = heart.beats();
        let last = beats.last().expect("eight beats");
        let captured = beats.iter().all(|b| b.activations.iter().all(|c| *c == 1));
        let g = parameters.geometry;
        let hinge_mm = beats
            .iter()
            .skip(1)
            .map(|b| (g.short_axis * b.min_beta + g.mitral_port[0]) * 1e3)
            .fold(f64::INFINITY, f64::min);
        println!(
            "{name:<28} {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:>5.3} {:>7.1} {:>7.1} {:>5.2} {:>5} {:>7.2} {:>6.0}",
            last.hr_bpm,
            last.edv_ml,
            last.esv_ml,
            last.sv_ml,
            last.ef,
            last.pao_sys_mmhg,
            last.pao_dia_mmhg,
            last.co_l_min,
            captured,
            hinge_mm,
            last.stroke_work_mmhg_ml
        );
        if let Err(e) = physiology.check_model() {
            println!("{:<28} refused by the model check: {e}", "");
        }
    }
    Ok(())
}
