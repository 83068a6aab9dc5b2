//! Scenes in layers: the automatic scene of the data ([`super::auto`]), then partial scenes
//! and single keys over it, so that a scene file (or a Python dict, or the C ABI's JSON)
//! gives only what it wants to change and the command line changes a key without editing
//! JSON.
//!
//! The order is fixed: **automatic defaults < each [`SceneEdit`] in turn** (the CLI passes
//! the scene file, then its flags, then its `--set` keys). [`resolve`] returns the complete
//! scene JSON, which [`super::Scene::from_json_str`] reads; `tetcast scene` prints it.
//!
//! Merging follows JSON Merge Patch (RFC 7396): objects merge key by key, any other value
//! (numbers, strings, arrays, `true`) replaces what was there, `null` removes the key. On
//! top of that, keys that exclude each other replace their alternatives in the layer below:
//!
//! | a layer gives | removed from below |
//! |---|---|
//! | `transfer_function.points` or `.color` | the whole `transfer_function` below (its colours are the layer's) |
//! | `transfer_function.preset` / `.file` | `.file` / `.preset`, `.points`, `.color` |
//! | `transfer_function.opacity` / `.opacity_ramp` | `.opacity_ramp` / `.opacity` |
//! | `camera.projection: "orthographic"` / `camera.height` | `camera.fov_y_deg` |
//! | `camera.projection: "perspective"` / `camera.fov_y_deg` | `camera.height` |
//! | `sampling` | the whole `sampling` below |
//!
//! `camera.height` without a `projection` in the same layer makes the camera orthographic,
//! `camera.fov_y_deg` perspective. After the layers: an orthographic camera without a
//! `height` gets the height that frames the data as the automatic camera does; mode `iso`
//! without `isovalue` or `isosurfaces` gets the middle of the colour range as its isovalue
//! (ParaView's Contour default); a `component` given without a `transfer_function.range`
//! leaves the range to the rendered component's data ([`super::Scene::fitted`]).
//!
//! The field is chosen first (the last layer naming one, else [`super::auto::choose_field`]),
//! and the automatic scene is made for it, so its range is that field's. A field the data
//! lacks stays in the scene for the renderer to refuse (it lists the fields present).

use serde_json::{Map, Value};

use super::auto::{self, AutoOptions, DataSummary};
use crate::base::error::{Error, Result};
use crate::base::text::{one_line, short};

/// Most edits of one resolution (keys on a command line, layers of a binding).
pub const MAX_EDITS: usize = 1024;

/// Deepest key path of a [`SceneEdit::Set`] (`a.b[2].c` has depth 4).
pub const MAX_KEY_DEPTH: usize = 16;

/// One layer over the scene so far.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneEdit {
    /// A partial scene (a JSON object) merged over the scene so far (see the module
    /// documentation for the rules).
    Merge(Value),
    /// One key set to a value, replacing what was there (`camera.fov_y_deg` → `40`,
    /// `isosurfaces[0].value` → `0.5`); the key's alternatives in the same object are
    /// removed as a [`SceneEdit::Merge`] of it would. `what` names the edit in messages
    /// (`--set camera.fov_y_deg=40`).
    Set {
        /// The key path.
        key: KeyPath,
        /// The new value.
        value: Value,
        /// What the edit is called in messages.
        what: String,
    },
}

/// One step of a key path: an object key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeyStep {
    /// `name` in `a.name`.
    Key(String),
    /// `i` in `a[i]`.
    Index(usize),
}

/// A key path such as `camera.fov_y_deg` or `isosurfaces[1].color`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyPath(pub Vec<KeyStep>);

impl KeyPath {
    /// Parses `a.b[2].c`: keys of letters, digits and `_`, indices in brackets.
    pub fn parse(s: &str) -> std::result::Result<KeyPath, String> {
        let bad = |why: &str| format!("key '{}': {why}", short(s));
        let mut steps = Vec::new();
        for part in s.split('.') {
            let (name, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if name.is_empty() && (steps.is_empty() || rest.is_empty()) {
                return Err(bad("an empty name (give e.g. camera.fov_y_deg)"));
            }
            if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(bad("names are letters, digits and '_'"));
            }
            if !name.is_empty() {
                steps.push(KeyStep::Key(name.to_string()));
            }
            while !rest.is_empty() {
                let close = rest.find(']').ok_or_else(|| bad("a '[' without its ']'"))?;
                let i: usize = rest[1..close]
                    .parse()
                    .map_err(|_| bad("an index is a number in brackets: isosurfaces[0]"))?;
                steps.push(KeyStep::Index(i));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(bad("a name after ']' needs a '.'"));
                }
            }
        }
        if steps.len() > MAX_KEY_DEPTH {
            return Err(bad(&format!("deeper than {MAX_KEY_DEPTH} steps")));
        }
        Ok(KeyPath(steps))
    }
}

impl std::fmt::Display for KeyPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                KeyStep::Key(k) if i == 0 => write!(f, "{k}")?,
                KeyStep::Key(k) => write!(f, ".{k}")?,
                KeyStep::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

impl SceneEdit {
    /// `KEY=JSON` as the command line's `--set` gives it (`camera.fov_y_deg=40`,
    /// `mode="mip"`, `legend={"position": "bottom"}`). A value that is not JSON is taken as
    /// a string (`mode=mip`), so shells need no quoting for names.
    pub fn parse_set(arg: &str) -> std::result::Result<SceneEdit, String> {
        let (k, v) = arg.split_once('=').ok_or_else(|| {
            format!(
                "'{}': expected KEY=JSON, e.g. camera.fov_y_deg=40",
                short(arg)
            )
        })?;
        let key = KeyPath::parse(k.trim())?;
        let text = v.trim();
        let value = match serde_json::from_str::<Value>(text) {
            Ok(v) => v,
            Err(_) if looks_like_word(text) => Value::String(text.to_string()),
            Err(e) => {
                return Err(format!(
                    "'{}': the value is not JSON ({})",
                    short(text),
                    one_line(&e.to_string())
                ))
            }
        };
        Ok(SceneEdit::Set {
            key,
            value,
            what: format!("--set {}", short(arg)),
        })
    }
}

/// A bare word (a name, not a mistyped number, array or object).
fn looks_like_word(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(['[', '{', '"', '-', '+', '.'])
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

/// The complete scene: the automatic scene of `data` (made with `opts`) with `edits`
/// applied in order (see the module documentation). Errors: an edit that is not an object
/// or sets a key through a value that is not an object or array (naming the edit); the
/// automatic scene's own errors. A field the data lacks is kept as the edits give it (the
/// automatic scene is made for the default field): the renderer refuses it, listing the
/// fields. The result is not yet validated as a scene: [`super::Scene::from_json_str`] does
/// that, naming the JSON path.
pub fn resolve(data: &DataSummary, opts: &AutoOptions, edits: &[SceneEdit]) -> Result<Value> {
    if edits.len() > MAX_EDITS {
        return Err(Error::Unsupported(format!(
            "{} scene edits: at most {MAX_EDITS}",
            edits.len()
        )));
    }
    // What the edits give on their own decides the field and what is left to the data.
    let mut overlay = Value::Object(Map::new());
    for e in edits {
        apply(&mut overlay, e)?;
    }
    let mut opts = opts.clone();
    if let Some(f) = overlay.get("field") {
        match f.as_str() {
            // A field the data lacks is left to the renderer to refuse (it names the
            // data's fields, and the scene file's `field`); the automatic scene is then
            // the default field's. A grid of one unnamed array (NRRD) takes any name.
            Some(name)
                if name == crate::mesh::CONSTANT_FIELD
                    || data.fields.iter().any(|f| f.name == name) =>
            {
                opts.field = Some(name.to_string())
            }
            Some(_) => {}
            None => {
                return Err(Error::scene(
                    "field",
                    "expected the field's name (a string)",
                ))
            }
        }
    }
    let text = auto::default_scene_json(data, &opts)?;
    let mut scene: Value = serde_json::from_str(&text)
        .map_err(|e| Error::Unsupported(format!("the automatic scene: {e}")))?;
    let given_range = overlay
        .pointer("/transfer_function/range")
        .is_some_and(|r| !r.is_null());
    if overlay.get("component").is_some_and(|c| !c.is_null()) && !given_range {
        if let Some(tf) = scene
            .get_mut("transfer_function")
            .and_then(Value::as_object_mut)
        {
            tf.remove("range");
        }
    }
    let auto_camera = scene.get("camera").cloned();
    for e in edits {
        apply(&mut scene, e)?;
    }
    finish(&mut scene, auto_camera.as_ref());
    Ok(scene)
}

/// The edit that gave the key at JSON path `at` of a resolved scene (`camera.fov_y_deg`,
/// `isosurfaces[0].value`, as scene errors name it): the index in `edits` of the last one
/// that sets it, a key above it or a key below it; `None` when no edit did (the value is the
/// automatic scene's). The CLI names the flag or the file in an error this way.
pub fn which_edit(edits: &[SceneEdit], at: &str) -> Option<usize> {
    let at = KeyPath::parse(at).ok()?;
    let overlaps = |k: &KeyPath| {
        let n = k.0.len().min(at.0.len());
        k.0[..n] == at.0[..n]
    };
    edits.iter().rposition(|e| match e {
        SceneEdit::Set { key, .. } => overlaps(key),
        SceneEdit::Merge(patch) => {
            let mut cur = patch;
            for step in &at.0 {
                let next = match (step, cur) {
                    (KeyStep::Key(k), Value::Object(m)) => m.get(k),
                    (KeyStep::Index(i), Value::Array(a)) => a.get(*i),
                    // A value that is not an object or list holds the whole path.
                    _ => return true,
                };
                match next {
                    Some(v) => cur = v,
                    None => return false,
                }
            }
            true
        }
    })
}

/// [`resolve`] with one partial scene given as JSON text (what the bindings take); errors
/// in the text are the scene's (line and column).
pub fn resolve_text(data: &DataSummary, opts: &AutoOptions, partial: &str) -> Result<Value> {
    let v: Value = serde_json::from_str(partial).map_err(|e| Error::Scene {
        path: None,
        location: crate::base::error::Location::Element(format!(
            "line {}, column {}",
            e.line(),
            e.column()
        )),
        message: one_line(&e.to_string()),
    })?;
    resolve(data, opts, &[SceneEdit::Merge(v)])
}

/// One edit on `target`.
fn apply(target: &mut Value, e: &SceneEdit) -> Result<()> {
    match e {
        SceneEdit::Merge(patch) => {
            if !patch.is_object() {
                return Err(Error::scene(
                    "(top level)",
                    "a scene is a JSON object ({\"camera\": …, \"field\": …})",
                ));
            }
            merge(target, patch, &[]);
            Ok(())
        }
        SceneEdit::Set { key, value, what } => {
            set(target, key, value.clone()).map_err(|m| Error::Unsupported(format!("{what}: {m}")))
        }
    }
}

/// RFC 7396 merge of `patch` into `target` at key path `at` (object keys from the root),
/// with the alternatives rule.
fn merge(target: &mut Value, patch: &Value, at: &[&str]) {
    let Value::Object(p) = patch else {
        *target = patch.clone();
        return;
    };
    if !target.is_object() {
        *target = Value::Object(Map::new());
    }
    let Value::Object(t) = target else {
        return;
    };
    for k in p.keys() {
        exclude(t, p, at, k);
    }
    for (k, v) in p {
        if v.is_null() {
            t.remove(k);
            continue;
        }
        let mut path = at.to_vec();
        path.push(k.as_str());
        if replaces_whole(&path, v) {
            t.insert(k.clone(), strip_nulls(v));
            continue;
        }
        let slot = t.entry(k.clone()).or_insert(Value::Null);
        merge(slot, v, &path);
    }
}

/// A value with the `null` members of its objects removed (what a merge of it over nothing
/// leaves).
fn strip_nulls(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(_, x)| !x.is_null())
                .map(|(k, x)| (k.clone(), strip_nulls(x)))
                .collect(),
        ),
        other => other.clone(),
    }
}

/// Sections a layer gives whole: a transfer function with its own colours, `sampling`.
fn replaces_whole(path: &[&str], v: &Value) -> bool {
    match path {
        ["transfer_function"] => v.get("points").is_some() || v.get("color").is_some(),
        ["sampling"] => true,
        _ => false,
    }
}

/// Removes from `t` (the object at `at`) the alternatives of key `k` of the layer `layer`.
fn exclude(t: &mut Map<String, Value>, layer: &Map<String, Value>, at: &[&str], k: &str) {
    let drop: &[&str] = match (at, k) {
        (["transfer_function"], "preset") => &["file", "points", "color"],
        (["transfer_function"], "file") => &["preset", "points", "color"],
        (["transfer_function"], "opacity") => &["opacity_ramp"],
        (["transfer_function"], "opacity_ramp") => &["opacity"],
        (["camera"], "projection") => match layer.get(k).and_then(Value::as_str) {
            Some("orthographic") => &["fov_y_deg"],
            Some("perspective") => &["height"],
            _ => &[],
        },
        (["camera"], "height") => &["fov_y_deg"],
        (["camera"], "fov_y_deg") => &["height"],
        _ => &[],
    };
    for d in drop {
        if !layer.contains_key(*d) {
            t.remove(*d);
        }
    }
    // A size or an angle alone decides the projection.
    if at == ["camera"] && !layer.contains_key("projection") {
        match k {
            "height" => {
                t.insert("projection".into(), "orthographic".into());
            }
            "fov_y_deg" => {
                t.insert("projection".into(), "perspective".into());
            }
            _ => {}
        }
    }
}

/// Sets `key` in `target` to `value` (objects made on the way; an index must exist).
fn set(target: &mut Value, key: &KeyPath, value: Value) -> std::result::Result<(), String> {
    let Some((last, init)) = key.0.split_last() else {
        return Err("an empty key".into());
    };
    let mut at: Vec<&str> = Vec::new();
    let mut cur = target;
    let mut keys_only = true;
    for step in init {
        cur = step_into(cur, step, key)?;
        match step {
            KeyStep::Key(k) if keys_only => at.push(k),
            _ => keys_only = false,
        }
    }
    match last {
        KeyStep::Key(k) => {
            if !cur.is_object() {
                if cur.is_null() || cur.is_boolean() {
                    *cur = Value::Object(Map::new());
                } else {
                    return Err(format!("'{key}': what holds '{k}' is not an object"));
                }
            }
            let Value::Object(m) = cur else {
                return Err(format!("'{key}': not an object"));
            };
            let mut layer = Map::new();
            layer.insert(k.clone(), value.clone());
            if keys_only {
                exclude(m, &layer, &at, k);
            }
            if value.is_null() {
                m.remove(k);
            } else {
                m.insert(k.clone(), value);
            }
            Ok(())
        }
        KeyStep::Index(i) => match cur {
            Value::Array(a) if *i < a.len() => {
                a[*i] = value;
                Ok(())
            }
            Value::Array(a) if *i == a.len() => {
                a.push(value);
                Ok(())
            }
            Value::Array(a) => Err(format!(
                "'{key}': index {i}, but the list has {} entries",
                a.len()
            )),
            Value::Null if *i == 0 => {
                *cur = Value::Array(vec![value]);
                Ok(())
            }
            Value::Null => Err(format!("'{key}': index {i}, but there is no list")),
            _ => Err(format!("'{key}': not a list")),
        },
    }
}

/// The value at `step` of `cur`, made (an empty object, or a list's next entry) if absent.
fn step_into<'a>(
    cur: &'a mut Value,
    step: &KeyStep,
    key: &KeyPath,
) -> std::result::Result<&'a mut Value, String> {
    match step {
        KeyStep::Key(k) => {
            if cur.is_null() || cur.is_boolean() {
                *cur = Value::Object(Map::new());
            }
            match cur {
                Value::Object(m) => Ok(m.entry(k.clone()).or_insert(Value::Null)),
                _ => Err(format!("'{key}': what holds '{k}' is not an object")),
            }
        }
        KeyStep::Index(i) => {
            if cur.is_null() && *i == 0 {
                *cur = Value::Array(Vec::new());
            }
            let Value::Array(a) = cur else {
                return Err(if cur.is_null() {
                    format!("'{key}': index {i}, but there is no list")
                } else {
                    format!("'{key}': not a list")
                });
            };
            if *i == a.len() {
                a.push(Value::Null);
            }
            let n = a.len();
            a.get_mut(*i)
                .ok_or_else(|| format!("'{key}': index {i}, but the list has {n} entries"))
        }
    }
}

/// The rules after the layers (see the module documentation).
fn finish(scene: &mut Value, auto_camera: Option<&Value>) {
    // An orthographic camera without a height: the automatic framing's.
    let ortho = scene.pointer("/camera/projection").and_then(Value::as_str) == Some("orthographic");
    if ortho && scene.pointer("/camera/height").is_none() {
        if let Some(h) = auto_camera.and_then(framing_height) {
            if let Some(c) = scene.get_mut("camera").and_then(Value::as_object_mut) {
                c.insert("height".into(), h.into());
            }
        }
    }
    // Mode iso without a surface: the middle of the colour range.
    let iso = scene.get("mode").and_then(Value::as_str) == Some("iso");
    if iso && scene.get("isovalue").is_none() && scene.get("isosurfaces").is_none() {
        let mid = scene
            .pointer("/transfer_function/range")
            .and_then(Value::as_array)
            .and_then(|r| Some((r.first()?.as_f64()? + r.get(1)?.as_f64()?) / 2.0));
        if let (Some(m), Some(o)) = (mid, scene.as_object_mut()) {
            o.insert("isovalue".into(), m.into());
        }
    }
}

/// The world height of the image plane through the target of a perspective camera (eye,
/// target, fov): what an orthographic camera needs to frame the same.
fn framing_height(c: &Value) -> Option<f64> {
    let v3 = |k: &str| -> Option<[f64; 3]> {
        let a = c.get(k)?.as_array()?;
        Some([
            a.first()?.as_f64()?,
            a.get(1)?.as_f64()?,
            a.get(2)?.as_f64()?,
        ])
    };
    let (e, t) = (v3("eye")?, v3("target")?);
    let d = ((e[0] - t[0]).powi(2) + (e[1] - t[1]).powi(2) + (e[2] - t[2]).powi(2)).sqrt();
    let fov = c.get("fov_y_deg")?.as_f64()?;
    let h = 2.0 * d * (fov.to_radians() / 2.0).tan();
    (h.is_finite() && h > 0.0).then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn merged(base: Value, patch: Value) -> Value {
        let mut b = base;
        apply(&mut b, &SceneEdit::Merge(patch)).unwrap();
        b
    }

    #[test]
    fn merge_follows_rfc7396() {
        // RFC 7396, appendix A (a selection).
        assert_eq!(
            merged(json!({"a": "b"}), json!({"a": "c"})),
            json!({"a": "c"})
        );
        assert_eq!(
            merged(json!({"a": "b"}), json!({"b": "c"})),
            json!({"a": "b", "b": "c"})
        );
        assert_eq!(
            merged(json!({"a": "b", "b": "c"}), json!({"a": null})),
            json!({"b": "c"})
        );
        assert_eq!(
            merged(json!({"a": ["b"]}), json!({"a": "c"})),
            json!({"a": "c"})
        );
        assert_eq!(
            merged(
                json!({"a": {"b": "c"}}),
                json!({"a": {"b": "d", "c": null}})
            ),
            json!({"a": {"b": "d"}})
        );
        assert_eq!(
            merged(json!({"a": [{"b": "c"}]}), json!({"a": [1]})),
            json!({"a": [1]})
        );
        assert_eq!(
            merged(json!({"e": null}), json!({"a": 1})),
            json!({"e": null, "a": 1})
        );
        assert_eq!(
            merged(json!({}), json!({"a": {"bb": {"ccc": null}}})),
            json!({"a": {"bb": {}}})
        );
    }

    #[test]
    fn alternatives_replace_each_other() {
        let base = json!({"transfer_function": {"preset": "Cool to Warm", "range": [0, 1], "opacity_ramp": [0, 0.6], "unit_distance": 2}});
        let m = merged(
            base.clone(),
            json!({"transfer_function": {"opacity": [[0, 0], [1, 1]]}}),
        );
        assert_eq!(m["transfer_function"].get("opacity_ramp"), None);
        assert_eq!(m["transfer_function"]["range"], json!([0, 1]));
        let m = merged(
            base.clone(),
            json!({"transfer_function": {"points": [[0, 1, 1, 1, 0]]}}),
        );
        assert_eq!(m["transfer_function"], json!({"points": [[0, 1, 1, 1, 0]]}));
        let m = merged(base, json!({"transfer_function": {"file": "m.json"}}));
        assert_eq!(m["transfer_function"].get("preset"), None);
        let cam =
            json!({"camera": {"projection": "perspective", "fov_y_deg": 30, "eye": [1, 0, 0]}});
        let m = merged(cam.clone(), json!({"camera": {"height": 2}}));
        assert_eq!(
            m["camera"],
            json!({"projection": "orthographic", "height": 2, "eye": [1, 0, 0]})
        );
        let m = merged(cam, json!({"camera": {"projection": "orthographic"}}));
        assert_eq!(m["camera"].get("fov_y_deg"), None);
    }

    #[test]
    fn set_makes_the_path_and_checks_indices() {
        let mut v = json!({"legend": true, "isosurfaces": [{"value": 1}]});
        let e = |s: &str| SceneEdit::parse_set(s).unwrap();
        apply(&mut v, &e("legend.position=bottom")).unwrap();
        apply(&mut v, &e("isosurfaces[0].color=[1,0,0]")).unwrap();
        apply(&mut v, &e("isosurfaces[1].value=2.5")).unwrap();
        apply(&mut v, &e("camera.fov_y_deg=40")).unwrap();
        assert_eq!(v["legend"], json!({"position": "bottom"}));
        assert_eq!(
            v["isosurfaces"],
            json!([{"value": 1, "color": [1, 0, 0]}, {"value": 2.5}])
        );
        assert_eq!(
            v["camera"],
            json!({"fov_y_deg": 40, "projection": "perspective"})
        );
        assert!(apply(&mut v, &e("isosurfaces[5].value=1")).is_err());
        assert!(apply(&mut v, &e("camera.fov_y_deg.x=1")).is_err());
        for bad in [
            "=1", "a..b=1", "a[x]=1", "a[1=1", "noequals", "a=[1,", "a=-x",
        ] {
            assert!(SceneEdit::parse_set(bad).is_err(), "{bad}");
        }
        assert_eq!(
            SceneEdit::parse_set("mode=mip").unwrap(),
            SceneEdit::Set {
                key: KeyPath(vec![KeyStep::Key("mode".into())]),
                value: json!("mip"),
                what: "--set mode=mip".into()
            }
        );
    }
}
