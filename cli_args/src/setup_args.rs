//! The flags every process of an arm takes alike, defined once: `--instance`
//! ([`InstanceArgs`]), `--verbose` ([`VerboseArgs`]) and `--arm` / `--world`
//! ([`SetupArgs`]), flattened into
//! each binary's command line with `#[command(flatten)]`, and the one loading
//! of the arm and world they name ([`SetupArgs::load`]), with its messages.
//! armd, armsim and armhw take both; armctl takes `--arm` / `--world` where a
//! subcommand needs them (its `--instance` is global, with per-subcommand
//! defaults, so it is its own).
use inchworm_kinematics::bounds::{check_home, HomeOutsideLimits};
use inchworm_kinematics::{ArmModel, ModelError, World, WorldError};
use inchworm_protocol::DEFAULT_INSTANCE;

/// `--instance`.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct InstanceArgs {
    /// Instance name: the prefix of every iceoryx2 service; armd, its backend
    /// (armsim or armhw) and armctl must be given the same one.
    #[arg(long, value_name = "NAME", default_value = DEFAULT_INSTANCE)]
    pub instance: String,
}

/// `--verbose`: iceoryx2's own log lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::Args)]
pub struct VerboseArgs {
    /// Show iceoryx2's own warnings and infos (hidden by default; `IOX2_LOG_LEVEL` also works).
    #[arg(long)]
    pub verbose: bool,
}

impl VerboseArgs {
    /// Set iceoryx2's log level: infos with `--verbose`, else only what the user sets.
    pub fn apply(&self) {
        if self.verbose {
            inchworm_protocol::set_log_level_exactly(inchworm_protocol::LogLevel::Info);
        } else {
            inchworm_protocol::set_log_level_quiet();
        }
    }
}

/// `--arm` and `--world`.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct SetupArgs {
    /// Arm model: a preset (`default`, `seed`) or a TOML file. armd and its
    /// backend must be given the same one.
    #[arg(long, value_name = "NAME|FILE", default_value = "default")]
    pub arm: String,
    /// World of docking bases: a preset (`default`) or a TOML file; the arm
    /// starts latched by end 0 on its first base. armd and its backend must be
    /// given the same one.
    #[arg(long, value_name = "NAME|FILE", default_value = "default")]
    pub world: String,
}

/// Why the arm or world named by the flags cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupLoadError {
    #[error("--arm {value}: {source}")]
    Arm {
        value: String,
        source: Box<ModelError>,
    },
    #[error("--world {value}: {source}")]
    World {
        value: String,
        source: Box<WorldError>,
    },
    #[error("--world {world} with --arm {arm}: {source}")]
    Home {
        arm: String,
        world: String,
        source: Box<HomeOutsideLimits>,
    },
}

impl SetupArgs {
    /// The arm and the world, each checked as it loads, and the world's home
    /// inside the arm's joint limits.
    pub fn load(&self) -> Result<(ArmModel, World), SetupLoadError> {
        let arm = ArmModel::load(&self.arm).map_err(|source| SetupLoadError::Arm {
            value: self.arm.clone(),
            source: Box::new(source),
        })?;
        let world = World::load(&self.world).map_err(|source| SetupLoadError::World {
            value: self.world.clone(),
            source: Box::new(source),
        })?;
        check_home(&world, &arm).map_err(|source| SetupLoadError::Home {
            arm: self.arm.clone(),
            world: self.world.clone(),
            source: Box::new(source),
        })?;
        Ok((arm, world))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        instance: InstanceArgs,
        #[command(flatten)]
        setup: SetupArgs,
    }

    #[test]
    fn the_defaults_are_the_default_instance_arm_and_world() {
        let cli = Cli::parse_from(["x"]);
        assert_eq!(cli.instance.instance, DEFAULT_INSTANCE);
        let (arm, world) = cli.setup.load().expect("presets load");
        assert_eq!(
            (arm.name.as_str(), world.name.as_str()),
            ("default", "default")
        );
    }

    #[test]
    fn a_missing_file_is_refused_naming_the_flag_and_the_value() {
        let cli = Cli::parse_from(["x", "--world", "/nonexistent/w.toml"]);
        let e = cli.setup.load().unwrap_err();
        assert!(matches!(e, SetupLoadError::World { .. }), "{e:?}");
        assert!(
            e.to_string().starts_with("--world /nonexistent/w.toml: "),
            "{e}"
        );
        let cli = Cli::parse_from(["x", "--arm", "nope"]);
        assert!(cli
            .setup
            .load()
            .unwrap_err()
            .to_string()
            .starts_with("--arm nope: "));
    }

    #[test]
    fn a_home_outside_the_arms_limits_names_both_flags() {
        let dir = tempfile::tempdir().unwrap();
        let mut text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/worlds/default.toml"
        ))
        .unwrap();
        let home_line = text
            .lines()
            .find(|l| l.trim_start().starts_with("home"))
            .expect("the default world has a home")
            .to_string();
        text = text.replace(&home_line, "home = [9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]");
        let path = dir.path().join("w.toml");
        std::fs::write(&path, text).unwrap();
        let world = path.to_str().unwrap();
        let cli = Cli::parse_from(["x", "--world", world]);
        let e = cli.setup.load().unwrap_err();
        assert!(matches!(e, SetupLoadError::Home { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with(&format!("--world {world} with --arm default: ")),
            "{e}"
        );
    }
}
