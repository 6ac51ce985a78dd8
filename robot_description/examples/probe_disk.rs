use robot_description::{Approach, Chain, Pose2, TableGeometry, kinematics::IkOptions};
fn main() {
    let chain = Chain::fetch();
    let a = Approach::default();
    let table = TableGeometry {
        corner: Pose2::new(0.0, 0.0, 0.0),
        width: 4.0,
        depth: 4.0,
        height: 0.72,
    };
    let base = table.stand_pose([2.0, 0.0], std::f64::consts::FRAC_PI_2, &a);
    for phi_deg in [0.0f64, 10.0, 30.0, 60.0, 90.0] {
        let phi = phi_deg.to_radians();
        let s: String = (0..80)
            .map(|i| {
                let r = i as f64 * 0.01;
                let p = [2.0 + r * phi.cos(), r * phi.sin()];
                if table
                    .overhand_grasp(&chain, &base, p, 0.06, 0.10, &IkOptions::default())
                    .is_ok()
                {
                    '#'
                } else {
                    '.'
                }
            })
            .collect();
        println!("{phi_deg:>4}: {s}");
    }
    // depth rows: for depth d, lateral offsets
    for d in [0.0f64, 0.02, 0.04, 0.06, 0.1] {
        let s: String = (-60..=60)
            .step_by(2)
            .map(|i| {
                let x = i as f64 * 0.01;
                let p = [2.0 + x, d];
                if table
                    .overhand_grasp(&chain, &base, p, 0.06, 0.10, &IkOptions::default())
                    .is_ok()
                {
                    '#'
                } else {
                    '.'
                }
            })
            .collect();
        println!("d={d:.2}: {s}");
    }
}
