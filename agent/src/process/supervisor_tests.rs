use super::*;
use crate::test_support::upright_frame as frame;
use std::time::Duration;

fn scenario(kind: &str, step_mode: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "name = \"r\"\nduration_s = 10.0\nstep_mode = \"{step_mode}\"\n[[robots]]\nid = 0\nrole = \"leader\"\n[controller]\nkind = \"{kind}\"\n"
    ))
    .unwrap()
}

#[test]
fn a_lying_robot_rises_through_the_crouch_then_stands_then_walks() {
    let s = scenario("walk", "lockstep");
    let home = s.robot.home_q_rad;
    let splayed = [0.0, 0.2, -0.6];
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    assert!(matches!(sup.mode(), Mode::Control(Drive::Walk)));
    assert!(sup.restart(Some(&frame(5.0, splayed))).unwrap(), "lies");
    assert_eq!(sup.mode(), Mode::Rise);
    // Half-way through the first phase the knees are driven towards the crouch (more folded).
    let t = sup.step(&frame(5.5, splayed)).unwrap();
    assert!(t.telemetry.is_none());
    let tau = &t.command.tau_nm;
    assert_eq!(tau.len(), 12);
    assert!(tau[1] > 0.0 && tau[2] < 0.0, "{tau:?}");
    assert_eq!(sup.mode(), Mode::Rise);
    // The rise is over after two phases; the stand controller then holds the robot.
    let t = sup.step(&frame(7.0, home)).unwrap();
    assert_eq!(sup.mode(), Mode::StandUp);
    assert_eq!(t.telemetry.expect("tick 3500").controller, "stand");
    // Standing still at home for less than the minimum: still held.
    sup.step(&frame(7.5, home)).unwrap();
    assert_eq!(sup.mode(), Mode::StandUp);
    // Stood 1.1 s at home: the walking controller answers this very frame.
    let t = sup.step(&frame(8.1, home)).unwrap();
    assert!(
        matches!(sup.mode(), Mode::Control(Drive::Walk)),
        "{:?}",
        sup.mode()
    );
    assert_eq!(t.telemetry.expect("tick 4050").controller, "walk");
}

#[test]
fn a_robot_that_collapses_while_held_rises_again() {
    let s = scenario("walk", "lockstep");
    let home = s.robot.home_q_rad;
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    assert!(!sup.restart(Some(&frame(3.0, home))).unwrap());
    assert_eq!(
        sup.mode(),
        Mode::StandUp,
        "a robot at home does not rise first"
    );
    let collapsed = [0.0, home[1] + 1.0, home[2]];
    // The stand controller still answers the collapse tick; the rise starts from the next.
    let t = sup.step(&frame(3.2, collapsed)).unwrap();
    assert_eq!(t.telemetry.expect("tick 1600").controller, "stand");
    assert_eq!(sup.mode(), Mode::Rise);
    let t = sup.step(&frame(3.3, collapsed)).unwrap();
    assert!(t.telemetry.is_none(), "rising");
    assert_eq!(sup.mode(), Mode::Rise);
}

#[test]
fn a_standing_controller_needs_no_recovery() {
    let s = scenario("stand", "lockstep");
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    assert!(!sup.restart(Some(&frame(3.0, [0.0, 0.2, -0.6]))).unwrap());
    assert_eq!(sup.mode(), Mode::Control(Drive::Stand));
    let t = sup.step(&frame(3.0, s.robot.home_q_rad)).unwrap();
    assert_eq!(t.telemetry.unwrap().controller, "stand");
}

#[test]
fn safe_lasts_until_the_restart_and_keeps_the_statistics() {
    let s = scenario("walk", "real_time");
    let home = s.robot.home_q_rad;
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    sup.restart(Some(&frame(3.0, home))).unwrap();
    sup.make_safe();
    assert!(sup.is_safe());
    assert_eq!(sup.mode(), Mode::Safe);
    sup.restart(None).unwrap();
    assert!(!sup.is_safe());
    assert!(matches!(sup.mode(), Mode::Control(_)));
}

#[test]
fn without_a_usable_plan_the_walking_controller_falls_back_to_standing() {
    let s = scenario("walk", "real_time");
    let home = s.robot.home_q_rad;
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    // Tick 500 asks for a plan and starts the gait clock (the gait itself starts later).
    sup.step(&frame(1.0, home)).unwrap();
    assert_eq!(sup.mode(), Mode::Control(Drive::Walk));
    assert_eq!(sup.agent.stats().stand_fallback_ticks, 0);
    // Long after the gait started any plan is older than the horizon.
    let mut late = frame(20.0, home);
    late.tick += 1;
    sup.step(&late).unwrap();
    assert_eq!(sup.mode(), Mode::Control(Drive::StandFallback));
    assert_eq!(sup.finish().stand_fallback_ticks, 1);
}

#[test]
fn lockstep_installs_a_plan_exactly_at_its_due_tick() {
    let s = scenario("walk", "lockstep");
    let home = s.robot.home_q_rad;
    let period = s.controller.walk.mpc_period_ticks;
    let mut sup = Supervisor::new(&s, RobotId(0)).unwrap();
    let mut f = frame(1.0, home);
    let k = f.tick;
    assert!(k.is_multiple_of(period));
    sup.step(&f).unwrap();
    // The plan has long arrived; before its due tick it still waits in the channel.
    std::thread::sleep(Duration::from_millis(300));
    for tick in k + 1..k + period {
        f.tick = tick;
        sup.step(&f).unwrap();
        assert!(sup.agent.stats().solve_ms.is_empty(), "installed at {tick}");
    }
    f.tick = k + period;
    sup.step(&f).unwrap();
    assert_eq!(sup.agent.stats().solve_ms.len(), 1);
}
