//! `armctl jog` in a terminal: keys held move the arm, a key let go stops it, and the
//! screen shows the joints and the nearest obstacle as it goes.
//!
//! Terminals report a key press, then (after the keyboard's repeat delay, typically
//! 250 to 600 ms) its auto-repeats, and most report no release at all. Where the
//! terminal speaks the kitty keyboard protocol (kitty, foot, WezTerm, Ghostty) the
//! release is reported and ends the motion at once. Elsewhere a first press keeps
//! the jog alive for [`FIRST_PRESS_HOLD`] (longer than the repeat delay), each repeat
//! for [`REPEAT_HOLD`]; once no repeat comes, armctl stops sending and the daemon's
//! 200 ms deadman brings the arm to a hold. Space stops at once in both cases.
//!
//! The nearest obstacle is the planner's clearance (the same collision model the
//! planner and the daemon's jog check use) of the joints the daemon reports.
use crate::daemon_link::{DaemonLink, LinkError};
use crate::plan_commands::{standing, PlanCommandError, Setup, Standing};
use crossterm::event::{
    self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers, KeyboardEnhancementFlags,
    PopKeyboardEnhancementFlags, PushKeyboardEnhancementFlags,
};
use crossterm::{cursor, execute, queue, terminal};
use inchworm_kinematics::{Chain, CollisionModel, JointVector, Pose, JOINTS};
use inchworm_protocol::CALL_TIMEOUT;
use inchworm_protocol::{monotonic_ns, Command, JogFrameCode, Status};
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};
use thiserror::Error;

/// A first press moves the arm this long without a repeat (above common repeat delays).
pub const FIRST_PRESS_HOLD: Duration = Duration::from_millis(650);
/// Each auto-repeat keeps it moving this long (above common repeat intervals).
pub const REPEAT_HOLD: Duration = Duration::from_millis(120);
/// How often a held jog is sent again (well inside the daemon's 200 ms deadman).
const RESEND: Duration = Duration::from_millis(50);
/// How often the screen is redrawn from a new status.
const REDRAW: Duration = Duration::from_millis(100);
/// The speed steps `[` and `]` choose from: shares of the daemon's jog caps.
const SPEED_STEPS: [f64; 5] = [0.0625, 0.125, 0.25, 0.5, 1.0];
/// Joint jogs are asked at up to this speed (rad/s; the daemon caps it per joint).
const JOINT_SPEED: f64 = 0.5;
/// Cartesian jogs are asked at up to these (m/s, rad/s; the daemon caps them).
const LINEAR_SPEED: f64 = 0.05;
const ANGULAR_SPEED: f64 = 0.2;

#[derive(Debug, Error)]
pub enum InteractiveJogError {
    #[error("`armctl jog` without a subcommand drives the arm from a terminal's keys; stdin is not a terminal (use `armctl jog joint` or `armctl jog cartesian`)")]
    NotATerminal,
    #[error(transparent)]
    Setup(#[from] PlanCommandError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("terminal: {0}")]
    Terminal(#[from] std::io::Error),
}

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Move along `motion` while the key is held.
    Move(Motion),
    /// Jog joint J (1 to 7) from now on.
    SelectJoint(u8),
    /// Switch between joint and Cartesian jogging.
    ToggleMode,
    /// Switch the Cartesian frame between the world's and the end's.
    ToggleFrame,
    Slower,
    Faster,
    /// Stop now.
    Stop,
    Quit,
}

/// One motion key: a sign on the selected joint, or a Cartesian axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    Joint(i8),
    /// Axis 0..3 linear x y z, 3..6 angular x y z; sign +1 or -1.
    Axis(usize, i8),
}

/// The key map (shown on screen by [`HELP`]).
pub fn action(key: &KeyEvent) -> Option<Action> {
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(Action::Quit);
    }
    let axis = |a: usize, s: i8| Some(Action::Move(Motion::Axis(a, s)));
    match key.code {
        KeyCode::Char(c @ '1'..='7') => Some(Action::SelectJoint(c as u8 - b'0')),
        KeyCode::Up | KeyCode::Char('+') | KeyCode::Char('=') => {
            Some(Action::Move(Motion::Joint(1)))
        }
        KeyCode::Down | KeyCode::Char('-') => Some(Action::Move(Motion::Joint(-1))),
        KeyCode::Char('w') => axis(0, 1),
        KeyCode::Char('s') => axis(0, -1),
        KeyCode::Char('a') => axis(1, 1),
        KeyCode::Char('d') => axis(1, -1),
        KeyCode::Char('r') => axis(2, 1),
        KeyCode::Char('v') => axis(2, -1),
        KeyCode::Char('i') => axis(3, 1),
        KeyCode::Char('k') => axis(3, -1),
        KeyCode::Char('j') => axis(4, 1),
        KeyCode::Char('l') => axis(4, -1),
        KeyCode::Char('u') => axis(5, 1),
        KeyCode::Char('o') => axis(5, -1),
        KeyCode::Char('c') => Some(Action::ToggleMode),
        KeyCode::Char('f') => Some(Action::ToggleFrame),
        KeyCode::Char('[') => Some(Action::Slower),
        KeyCode::Char(']') => Some(Action::Faster),
        KeyCode::Char(' ') => Some(Action::Stop),
        KeyCode::Char('q') | KeyCode::Esc => Some(Action::Quit),
        _ => None,
    }
}

pub const HELP: &str = "joint mode: 1-7 pick a joint, Up/+ and Down/- move it | c: Cartesian mode \
(w/s x, a/d y, r/v z, i/k j/l u/o turn about x y z; f: world/end frame) | [ ]: slower/faster | \
space: stop | q: quit";

/// Which key holds the arm moving, and until when: the rule of the module's header.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Hold {
    held: Option<(Motion, Instant)>,
}

impl Hold {
    /// A press (or repeat, `repeat`) of motion key `m` at `now`.
    pub fn press(&mut self, m: Motion, repeat: bool, now: Instant) {
        let same = self.held.is_some_and(|(h, _)| h == m);
        let keep = if repeat && same {
            REPEAT_HOLD
        } else {
            FIRST_PRESS_HOLD
        };
        self.held = Some((m, now + keep));
    }

    /// The terminal reported `m` let go (kitty keyboard protocol).
    pub fn release(&mut self, m: Motion) {
        if self.held.is_some_and(|(h, _)| h == m) {
            self.held = None;
        }
    }

    pub fn stop(&mut self) {
        self.held = None;
    }

    /// The motion to send at `now`, if a key still holds one.
    pub fn motion(&mut self, now: Instant) -> Option<Motion> {
        match self.held {
            Some((m, until)) if now < until => Some(m),
            _ => {
                self.held = None;
                None
            }
        }
    }
}

/// The jog a motion asks for, in the mode chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Selection {
    pub joint: u8,
    pub cartesian: bool,
    pub frame: JogFrameCode,
    /// Index into [`SPEED_STEPS`].
    pub speed_step: usize,
}

impl Default for Selection {
    fn default() -> Selection {
        Selection {
            joint: 1,
            cartesian: false,
            frame: JogFrameCode::World,
            speed_step: 2,
        }
    }
}

impl Selection {
    pub fn share(&self) -> f64 {
        SPEED_STEPS[self.speed_step.min(SPEED_STEPS.len() - 1)]
    }

    /// The jog command for `m` (a joint key in Cartesian mode or an axis key in
    /// joint mode asks for nothing).
    pub fn command(&self, m: Motion, sent_ns: u64) -> Option<Command> {
        let share = self.share();
        match (m, self.cartesian) {
            (Motion::Joint(sign), false) => Some(Command::jog_joint(
                self.joint,
                f64::from(sign) * JOINT_SPEED * share,
                sent_ns,
            )),
            (Motion::Axis(axis, sign), true) => {
                let mut v = [0.0; 6];
                let top = if axis < 3 {
                    LINEAR_SPEED
                } else {
                    ANGULAR_SPEED
                };
                v[axis] = f64::from(sign) * top * share;
                Some(Command::jog_cartesian(
                    [v[0], v[1], v[2]],
                    [v[3], v[4], v[5]],
                    self.frame,
                    sent_ns,
                ))
            }
            _ => None,
        }
    }
}

/// The planner's clearance of the arm standing as it stood at start.
struct Nearest {
    collision: CollisionModel,
    chain: Chain,
    root: Pose,
}

impl Nearest {
    fn new(s: &Standing) -> Nearest {
        let planner = s.planner();
        Nearest {
            collision: planner.collision_model(),
            chain: Chain::new(&s.model, s.stance.support),
            root: s.stance.root_in_world(&s.world),
        }
    }

    fn line(&self, s: &Standing, q: &JointVector) -> String {
        let c = self.collision.clearance(&self.chain, &self.root, q);
        format!(
            "nearest obstacle {:.3} m: link {} to {}",
            c.distance,
            c.link,
            s.planner().obstacle_name(c.obstacle)
        )
    }
}

/// Raw mode (and the kitty protocol where the terminal has it) for the session; the
/// terminal comes back as it was on every way out.
struct RawTerminal {
    enhanced: bool,
}

impl RawTerminal {
    fn enter() -> std::io::Result<RawTerminal> {
        terminal::enable_raw_mode()?;
        let enhanced = terminal::supports_keyboard_enhancement().unwrap_or(false);
        if enhanced {
            execute!(
                std::io::stdout(),
                PushKeyboardEnhancementFlags(KeyboardEnhancementFlags::REPORT_EVENT_TYPES)
            )?;
        }
        Ok(RawTerminal { enhanced })
    }
}

impl Drop for RawTerminal {
    fn drop(&mut self) {
        if self.enhanced {
            let _ = execute!(std::io::stdout(), PopKeyboardEnhancementFlags);
        }
        let _ = terminal::disable_raw_mode();
        println!();
    }
}

fn draw(
    out: &mut impl Write,
    sel: &Selection,
    moving: Option<Motion>,
    status: &Status,
    nearest: &str,
    note: &str,
) -> std::io::Result<()> {
    let mode = if sel.cartesian {
        format!(
            "Cartesian, {} frame",
            match sel.frame {
                JogFrameCode::End => "end",
                _ => "world",
            }
        )
    } else {
        format!("joint {}", sel.joint)
    };
    let q: Vec<String> = status.q.iter().map(|v| format!("{v:+.4}")).collect();
    let stop = status.jog_stop.as_str();
    let lines = [
        format!(
            "jog {mode} at {:.0} % of the caps, {}",
            sel.share() * 100.0,
            match moving {
                Some(_) => "moving",
                None => "holding",
            }
        ),
        format!("q [{}] rad", q.join(" ")),
        nearest.to_string(),
        if stop.is_empty() {
            note.to_string()
        } else {
            format!("daemon: {stop}")
        },
        HELP.to_string(),
    ];
    queue!(out, cursor::MoveToColumn(0))?;
    for line in &lines {
        queue!(out, terminal::Clear(terminal::ClearType::CurrentLine))?;
        write!(out, "{line}\r\n")?;
    }
    queue!(out, cursor::MoveUp(lines.len() as u16))?;
    out.flush()
}

/// `armctl jog` with no subcommand.
pub fn run(instance: &str, setup: &Setup) -> Result<i32, InteractiveJogError> {
    if !std::io::stdin().is_terminal() {
        return Err(InteractiveJogError::NotATerminal);
    }
    let standing = standing(instance, setup)?;
    let nearest = Nearest::new(&standing);
    let mut link = DaemonLink::open(instance)?;
    let raw = RawTerminal::enter()?;
    let mut out = std::io::stdout();
    let mut sel = Selection::default();
    let mut hold = Hold::default();
    let mut note = String::from(if raw.enhanced {
        "keys let go are reported: the arm stops when you let go"
    } else {
        "this terminal reports no key release: the arm stops once auto-repeat ends"
    });
    let mut last_sent = Instant::now() - RESEND;
    let mut last_drawn = Instant::now() - REDRAW;
    let mut status = link.status(Duration::from_secs(2))?;
    loop {
        if event::poll(Duration::from_millis(10))? {
            if let Event::Key(key) = event::read()? {
                let now = Instant::now();
                match (action(&key), key.kind) {
                    (Some(Action::Move(m)), KeyEventKind::Release) => hold.release(m),
                    (_, KeyEventKind::Release) => {}
                    (Some(Action::Move(m)), kind) => {
                        hold.press(m, kind == KeyEventKind::Repeat, now);
                    }
                    (Some(Action::SelectJoint(j)), _) => {
                        hold.stop();
                        sel.joint = j;
                    }
                    (Some(Action::ToggleMode), _) => {
                        hold.stop();
                        sel.cartesian = !sel.cartesian;
                    }
                    (Some(Action::ToggleFrame), _) => {
                        hold.stop();
                        sel.frame = match sel.frame {
                            JogFrameCode::World => JogFrameCode::End,
                            _ => JogFrameCode::World,
                        };
                    }
                    (Some(Action::Slower), _) => sel.speed_step = sel.speed_step.saturating_sub(1),
                    (Some(Action::Faster), _) => {
                        sel.speed_step = (sel.speed_step + 1).min(SPEED_STEPS.len() - 1);
                    }
                    (Some(Action::Stop), _) => hold.stop(),
                    (Some(Action::Quit), _) => break,
                    (None, _) => {}
                }
            }
        }
        let now = Instant::now();
        let moving = hold.motion(now);
        if let Some(m) = moving {
            if now.duration_since(last_sent) >= RESEND {
                last_sent = now;
                if let Some(cmd) = sel.command(m, monotonic_ns()) {
                    let r = link.call(&cmd, CALL_TIMEOUT)?;
                    if !r.is_accepted() {
                        hold.stop();
                        note = format!("refused: {}", r.reason);
                    }
                } else {
                    note = String::from("that key moves in the other mode (c switches)");
                }
            }
        }
        if now.duration_since(last_drawn) >= REDRAW {
            last_drawn = now;
            status = link.status(Duration::from_secs(2))?;
            let q = JointVector::from_column_slice(&status.q[..JOINTS]);
            draw(
                &mut out,
                &sel,
                moving,
                &status,
                &nearest.line(&standing, &q),
                &note,
            )?;
        }
    }
    drop(raw);
    let q: Vec<String> = status.q.iter().map(|v| format!("{v:.4}")).collect();
    println!("jog ended: the arm holds at [{}]", q.join(" "));
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(c: KeyCode) -> KeyEvent {
        KeyEvent::new(c, KeyModifiers::NONE)
    }

    #[test]
    fn a_first_press_outlasts_the_repeat_delay_and_repeats_keep_it_short() {
        let t0 = Instant::now();
        let mut hold = Hold::default();
        let up = Motion::Joint(1);
        hold.press(up, false, t0);
        // A keyboard's 500 ms repeat delay: still moving until the first repeat.
        assert_eq!(hold.motion(t0 + Duration::from_millis(500)), Some(up));
        hold.press(up, true, t0 + Duration::from_millis(500));
        assert_eq!(hold.motion(t0 + Duration::from_millis(590)), Some(up));
        // No repeat after that one: the key was let go; stop.
        assert_eq!(hold.motion(t0 + Duration::from_millis(700)), None);
        assert_eq!(hold.motion(t0 + Duration::from_millis(701)), None);
    }

    #[test]
    fn a_reported_release_or_space_stops_at_once_and_another_key_takes_over() {
        let t0 = Instant::now();
        let mut hold = Hold::default();
        let (up, down) = (Motion::Joint(1), Motion::Joint(-1));
        hold.press(up, false, t0);
        hold.release(down);
        assert_eq!(
            hold.motion(t0),
            Some(up),
            "another key's release does nothing"
        );
        hold.release(up);
        assert_eq!(hold.motion(t0), None);
        hold.press(up, false, t0);
        hold.press(down, true, t0);
        assert_eq!(
            hold.motion(t0 + REPEAT_HOLD * 2),
            Some(down),
            "a new key is a first press"
        );
        hold.stop();
        assert_eq!(hold.motion(t0), None);
    }

    #[test]
    fn keys_map_to_the_help_line() {
        assert_eq!(
            action(&key(KeyCode::Char('3'))),
            Some(Action::SelectJoint(3))
        );
        assert_eq!(action(&key(KeyCode::Char('8'))), None);
        assert_eq!(
            action(&key(KeyCode::Up)),
            Some(Action::Move(Motion::Joint(1)))
        );
        assert_eq!(
            action(&key(KeyCode::Char('-'))),
            Some(Action::Move(Motion::Joint(-1)))
        );
        assert_eq!(
            action(&key(KeyCode::Char('v'))),
            Some(Action::Move(Motion::Axis(2, -1)))
        );
        assert_eq!(
            action(&key(KeyCode::Char('u'))),
            Some(Action::Move(Motion::Axis(5, 1)))
        );
        assert_eq!(action(&key(KeyCode::Char(' '))), Some(Action::Stop));
        assert_eq!(action(&key(KeyCode::Esc)), Some(Action::Quit));
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(action(&ctrl_c), Some(Action::Quit));
        assert_eq!(action(&key(KeyCode::Char('c'))), Some(Action::ToggleMode));
    }

    #[test]
    fn a_motion_becomes_the_selected_jog_at_the_chosen_share() {
        let mut sel = Selection {
            joint: 4,
            ..Selection::default()
        };
        let c = sel.command(Motion::Joint(-1), 7).unwrap();
        assert_eq!(c.jog.joint, 4);
        assert!((c.jog.velocity[0] + JOINT_SPEED * 0.25).abs() < 1e-12);
        assert_eq!(sel.command(Motion::Axis(0, 1), 7), None, "joint mode");
        sel.cartesian = true;
        sel.speed_step = SPEED_STEPS.len() - 1;
        let c = sel.command(Motion::Axis(4, -1), 7).unwrap();
        assert!(
            (c.jog.velocity[4] + ANGULAR_SPEED).abs() < 1e-12,
            "{:?}",
            c.jog.velocity
        );
        assert_eq!(sel.command(Motion::Joint(1), 7), None, "Cartesian mode");
    }
}
