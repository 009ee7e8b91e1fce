//! The HTML: `web/walk.html` with three.js, uPlot, the page's own script and
//! style, and the data, all embedded, so the file needs no network.
use crate::replay_data::ReplayData;
use crate::station::{arm_view, station_view, ArmView, StationView};
use crate::PageError;
use inchworm_kinematics::{ArmModel, World};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The page's file name in a run folder.
pub const PAGE_FILE: &str = "walk.html";

const TEMPLATE: &str = include_str!("../web/walk.html");
const PAGE_CSS: &str = include_str!("../web/walk.css");
const PAGE_JS: &str = include_str!("../web/walk.js");
/// three.js r170, the last release whose npm package ships one self-contained minified module.
const THREE_JS: &str = include_str!("../web/vendor/three-0.170.0/three.module.min.js");
const UPLOT_JS: &str = include_str!("../web/vendor/uplot-1.6.32/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../web/vendor/uplot-1.6.32/uPlot.min.css");

#[derive(Debug, Clone, Serialize)]
struct PageData<'a> {
    /// `replay` or `live`.
    mode: &'static str,
    title: String,
    arm: ArmView,
    station: StationView,
    replay: Option<&'a ReplayData>,
    /// The instance a live page watches.
    instance: Option<&'a str>,
}

fn html(data: &PageData) -> String {
    // Inside <script> text, `</` could end the element; `<\/` is the same JSON.
    let json = serde_json::to_string(data)
        .expect("page data serialises")
        .replace("</", "<\\/");
    let title = data
        .title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    let mut out = String::with_capacity(TEMPLATE.len() + THREE_JS.len() + json.len() + 300_000);
    let mut rest = TEMPLATE;
    while let Some(start) = rest.find("@@") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("@@").expect("template markers come in pairs");
        out.push_str(match &after[..end] {
            "TITLE" => &title,
            "PAGE_CSS" => PAGE_CSS,
            "UPLOT_CSS" => UPLOT_CSS,
            "THREE_JS" => THREE_JS,
            "UPLOT_JS" => UPLOT_JS,
            "PAGE_JS" => PAGE_JS,
            "PAGE_DATA" => &json,
            other => panic!("unknown template marker {other}"),
        });
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    out
}

/// Reads the run in `dir` and writes `dir/walk.html`; returns its path and what to warn about.
pub fn write_replay_page(
    dir: &Path,
    model: &ArmModel,
    world: &World,
) -> Result<(PathBuf, Vec<String>), PageError> {
    let replay = ReplayData::read(dir, model, world)?;
    let page = html(&PageData {
        mode: "replay",
        title: format!("inchworm walk: {}", dir.display()),
        arm: arm_view(model),
        station: station_view(world),
        replay: Some(&replay),
        instance: None,
    });
    let path = dir.join(PAGE_FILE);
    // Whole or not at all (a full disk leaves no cut page).
    inchworm_protocol::replace_file(&path, page.as_bytes()).map_err(|e| PageError::Write {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    Ok((path, replay.warnings))
}

/// The page `armctl view` serves: the same page, fed by `/status` instead of a run.
pub fn live_page(model: &ArmModel, world: &World, instance: &str) -> String {
    html(&PageData {
        mode: "live",
        title: format!("inchworm live: {instance}"),
        arm: arm_view(model),
        station: station_view(world),
        replay: None,
        instance: Some(instance),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_marker_is_filled_and_no_script_is_cut_short() {
        let model = ArmModel::preset("default").unwrap();
        let world = World::preset("default").unwrap();
        let page = live_page(&model, &world, "a</script>b");
        assert!(!page.contains("@@"), "a marker is left");
        // One closing tag per opening tag: the instance name could not close a script.
        assert_eq!(
            page.matches("<script").count(),
            page.matches("</script>").count()
        );
        assert!(page.contains("a<\\/script>b"));
        for vendored in [THREE_JS, UPLOT_JS] {
            assert!(
                !vendored.contains("</script"),
                "vendored code would end its script"
            );
        }
    }
}
