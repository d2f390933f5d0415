//! `GET /openapi.json`: the OpenAPI 3.1 document, from the handlers' and
//! HTTP types' annotations (utoipa), with the `strata-schemas` JSON Schemas
//! (`strata_schemas::all_schemas`) as components: each schema's `$defs`
//! join the components and their `#/$defs/` references point there.

use serde_json::{Map, Value};
use utoipa::OpenApi;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};

use crate::http::{live, routes, sse, views};
use crate::problem::Problem;

#[derive(OpenApi)]
#[openapi(
    info(title = "Strata supervisor", description = "Compose behaviours on demand and react to infeasibility (issue #6)."),
    paths(
        routes::healthz,
        routes::list_robots,
        routes::list_primitives,
        routes::body,
        routes::list_behaviours,
        routes::add_behaviour,
        routes::active_behaviour,
        routes::activate,
        routes::patch_primitive,
        sse::events,
        live::live,
    ),
    components(schemas(
        Problem,
        views::RobotSummary,
        views::ReactionStatsView,
        views::PrimitiveView,
        live::Snapshot,
        views::PrimitivePatch,
        views::ActivateByName,
        views::Health,
        crate::events::SupervisorEvent,
        crate::events::ActivationSource,
    )),
    modifiers(&BearerScheme),
)]
struct ApiDoc;

struct BearerScheme;

impl utoipa::Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    }
}

/// The document.
pub fn document() -> Value {
    let mut doc = serde_json::to_value(ApiDoc::openapi()).unwrap_or_default();
    let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return doc;
    };
    for (_, schema) in strata_schemas::all_schemas() {
        let mut schema = retarget(schema);
        let Some(obj) = schema.as_object_mut() else {
            continue;
        };
        obj.remove("$schema");
        if let Some(Value::Object(defs)) = obj.remove("$defs") {
            schemas.extend(defs);
        }
        let title = obj.get("title").and_then(Value::as_str).map(str::to_string);
        if let Some(title) = title {
            schemas.insert(title, schema);
        }
    }
    doc
}

/// Rewrites `#/$defs/X` references to `#/components/schemas/X`.
fn retarget(value: Value) -> Value {
    match value {
        Value::Object(map) => Value::Object(
            map.into_iter()
                .map(|(k, v)| {
                    let v = match (k.as_str(), v) {
                        ("$ref", Value::String(r)) => {
                            Value::String(r.replacen("#/$defs/", "#/components/schemas/", 1))
                        }
                        (_, v) => retarget(v),
                    };
                    (k, v)
                })
                .collect::<Map<_, _>>(),
        ),
        Value::Array(items) => Value::Array(items.into_iter().map(retarget).collect()),
        other => other,
    }
}
