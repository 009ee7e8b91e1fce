//! The station as a `foxglove.SceneUpdate` in Foxglove's JSON encoding: every
//! base plate and every declared solid as a box in the `world` frame. The JSON
//! schema below describes the fields this writes (a subset of the full
//! message: cubes only); Foxglove and Lichtblick pick the message up by its
//! schema name.
use inchworm_kinematics::{Solid, World};
use serde_json::{json, Value};

pub const SCHEMA_NAME: &str = "foxglove.SceneUpdate";

/// Colours (r, g, b, a) of plates and of the other solids.
const PLATE_COLOUR: [f64; 4] = [0.55, 0.6, 0.7, 1.0];
const SOLID_COLOUR: [f64; 4] = [0.75, 0.72, 0.62, 0.6];

pub fn schema() -> Value {
    let number = json!({"type": "number"});
    let xyz = json!({"type": "object", "properties": {"x": number, "y": number, "z": number}});
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}});
    let cube = json!({"type": "object", "properties": {
        "pose": {"type": "object", "properties": {
            "position": xyz,
            "orientation": {"type": "object", "properties": {
                "x": number, "y": number, "z": number, "w": number}}}},
        "size": xyz,
        "color": {"type": "object", "properties": {"r": number, "g": number, "b": number, "a": number}}}});
    json!({
        "title": SCHEMA_NAME,
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {"type": "object"}},
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time,
                "frame_id": {"type": "string"},
                "id": {"type": "string"},
                "lifetime": time,
                "frame_locked": {"type": "boolean"},
                "metadata": {"type": "array", "items": {"type": "object", "properties": {
                    "key": {"type": "string"}, "value": {"type": "string"}}}},
                "cubes": {"type": "array", "items": cube}}}}},
    })
}

fn cube(solid: &Solid, colour: [f64; 4]) -> Value {
    let t = solid.pose.translation.vector;
    let r = solid.pose.rotation;
    let h = solid.half_extents;
    json!({
        "pose": {
            "position": {"x": t.x, "y": t.y, "z": t.z},
            "orientation": {"x": r.i, "y": r.j, "z": r.k, "w": r.w},
        },
        "size": {"x": 2.0 * h.x, "y": 2.0 * h.y, "z": 2.0 * h.z},
        "color": {"r": colour[0], "g": colour[1], "b": colour[2], "a": colour[3]},
    })
}

/// One entity per solid (the plates first, in base order), named for it, that
/// stays until replaced (lifetime zero), stamped `stamp_ns` since the epoch.
pub fn station_update(world: &World, stamp_ns: u64) -> Value {
    let time = json!({"sec": stamp_ns / 1_000_000_000, "nsec": stamp_ns % 1_000_000_000});
    let plates = world.bases.len();
    let entities: Vec<Value> = world
        .solids
        .iter()
        .enumerate()
        .map(|(i, solid)| {
            let colour = if i < plates {
                PLATE_COLOUR
            } else {
                SOLID_COLOUR
            };
            json!({
                "timestamp": time,
                "frame_id": crate::frames::WORLD,
                "id": solid.name,
                "lifetime": {"sec": 0, "nsec": 0},
                "frame_locked": false,
                "metadata": [{"key": "kind", "value": if i < plates { "plate" } else { "solid" }}],
                "arrows": [], "cubes": [cube(solid, colour)], "spheres": [], "cylinders": [],
                "lines": [], "triangles": [], "texts": [], "models": [],
            })
        })
        .collect();
    json!({"deletions": [], "entities": entities})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_solid_is_one_box_of_its_full_size() {
        let world = World::preset("default").unwrap();
        let update = station_update(&world, 1_500_000_000);
        let entities = update["entities"].as_array().unwrap();
        assert_eq!(entities.len(), world.solids.len());
        for (entity, solid) in entities.iter().zip(&world.solids) {
            assert_eq!(entity["id"], solid.name.as_str());
            let size = &entity["cubes"][0]["size"];
            assert_eq!(size["z"].as_f64().unwrap(), 2.0 * solid.half_extents.z);
            assert_eq!(entity["timestamp"], json!({"sec": 1, "nsec": 500_000_000}));
        }
    }
}
