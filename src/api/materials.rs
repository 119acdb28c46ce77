//! `/v1/materials`: upload (raw MERL bytes, streamed to a temporary file, then hashed and
//! validated before anything is committed), list, get, delete.
//!
//! Owns: the upload's size limit, deadline and status codes. Must not touch: SQL (calls the store).

use super::AppState;
use super::auth::Caller;
use super::error::{ApiError, Json, Problem, Query};
use super::types::{Material, MaterialPage};
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::StreamExt;
use serde::Deserialize;
use utoipa::IntoParams;

/// Query of `POST /v1/materials`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// A human name for the material (kept from the first upload of these bytes).
    #[param(max_length = 200)]
    pub name: Option<String>,
}

/// Query of the list endpoints.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct PageQuery {
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Items to skip (default 0).
    #[param(minimum = 0, maximum = 1000000000)]
    pub offset: Option<i64>,
}

/// Check pagination parameters.
pub(crate) fn page(limit: Option<i64>, offset: Option<i64>) -> Result<(i64, i64), ApiError> {
    let limit = limit.unwrap_or(100);
    let offset = offset.unwrap_or(0);
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::unprocessable(format!(
            "limit must be between 1 and 1000; got {limit}"
        )));
    }
    if !(0..=1_000_000_000).contains(&offset) {
        return Err(ApiError::unprocessable(format!(
            "offset must be between 0 and 1000000000; got {offset}"
        )));
    }
    Ok((limit, offset))
}

/// A listing's `cursor`: the id the page starts below. Any run of up to 19 digits is one (an id
/// past every row's starts at the newest, 0 gives an empty page), so every value the schema
/// allows is answered with a page.
pub(crate) fn cursor(c: Option<&str>) -> Result<Option<i64>, ApiError> {
    match c {
        None => Ok(None),
        Some(c) if !c.is_empty() && c.len() <= 19 && c.bytes().all(|b| b.is_ascii_digit()) => {
            Ok(Some(c.parse::<u64>().map_or(i64::MAX, |n| {
                i64::try_from(n).unwrap_or(i64::MAX)
            })))
        }
        Some(c) => Err(ApiError::unprocessable(format!(
            "cursor must be the next_cursor of a previous page; got '{c}'"
        ))),
    }
}

fn too_large(limit: usize) -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        format!(
            "the upload is larger than the limit of {limit} bytes; a MERL .binary file is \
             exactly {} bytes",
            crate::jobs::MERL_FILE_BYTES
        ),
    )
}

/// An upload is the file's raw bytes: `application/octet-stream`, or no `Content-Type` at all.
/// Anything else (a form, `text/plain`, JSON) is a client sending something other than the
/// file, or the file wrapped in an encoding the server does not undo: 415 with the fix.
fn check_upload_type(headers: &HeaderMap) -> Result<(), ApiError> {
    let Some(value) = headers.get(header::CONTENT_TYPE) else {
        return Ok(());
    };
    let text = String::from_utf8_lossy(value.as_bytes());
    let essence = text.split(';').next().unwrap_or("").trim();
    if essence.eq_ignore_ascii_case("application/octet-stream") {
        return Ok(());
    }
    Err(ApiError::new(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        format!(
            "uploads are the MERL file's raw bytes with Content-Type: application/octet-stream \
             (or none); got '{text}'. With curl: curl --data-binary @FILE.binary \
             -H 'Content-Type: application/octet-stream' .../v1/materials"
        ),
    ))
}

/// Upload a MERL `.binary` file as the raw request body.
#[utoipa::path(
    post,
    path = "/v1/materials",
    tag = "materials",
    params(UploadQuery),
    request_body(
        content = Vec<u8>,
        content_type = "application/octet-stream",
        description = "The MERL .binary file: a 12-byte header (int32 90, 90, 180) and \
                       3 × 1,458,000 little-endian doubles, 34,992,012 bytes in all."
    ),
    responses(
        (status = 201, description = "New bytes, stored", body = Material,
            links(("GetMaterial" = (operation_id = "get_material", parameters(("id" = "$response.body#/id")))))),
        (status = 200, description = "The same bytes were uploaded before", body = Material,
            links(("GetMaterial" = (operation_id = "get_material", parameters(("id" = "$response.body#/id")))))),
        (status = 400, description = "The body could not be read", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body arrived too slowly (by default, fewer than 1024 bytes in 10 s) or not within the upload deadline (120 s by default)", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Larger than the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "A Content-Type other than application/octet-stream", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Not a valid MERL file, with the reason", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "New bytes past the token's quota of stored bytes (with Retry-After)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn upload_material(
    State(st): State<AppState>,
    caller: Caller,
    Query(q): Query<UploadQuery>,
    headers: HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let limit = st.max_upload_bytes;
    check_upload_type(&headers)?;
    if let Some(name) = &q.name
        && name.chars().count() > 200
    {
        return Err(ApiError::unprocessable(
            "name is longer than 200 characters",
        ));
    }
    // Refuse before reading the body (curl's `Expect: 100-continue` then never sends it).
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return Err(too_large(limit));
    }
    // The body streams to a temporary file in the data directory without any permit, so a
    // slow client holds only its own connection and file; memory stays at a chunk per upload.
    let mut temp = st.store.object_temp().await?;
    let deadline = st.upload_deadline;
    let read = async {
        let mut stream = body.into_data_stream();
        while let Some(chunk) = stream.next().await {
            let chunk = chunk.map_err(|e| {
                ApiError::new(
                    StatusCode::BAD_REQUEST,
                    format!("the upload body could not be read: {e}"),
                )
            })?;
            if temp.len() + chunk.len() as u64 > limit as u64 {
                // Dropping the temporary file discards the upload. The rest of the body is read
                // and discarded after this answer (see `super::drain`), so the client reads the
                // 413 instead of a reset.
                return Err(too_large(limit));
            }
            temp.write(&chunk).await?;
        }
        Ok(())
    };
    match tokio::time::timeout(deadline, read).await {
        Ok(r) => r?,
        Err(_) => {
            return Err(ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "the upload did not arrive within the {:.0} s the server allows for one; \
                     send it again over a faster connection",
                    deadline.as_secs_f64()
                ),
            ));
        }
    }
    // At most `upload_permits` uploads are parsed, validated and hashed at a time (the CPU
    // step, and the only time a whole file is in memory), so a burst of uploads cannot fill the
    // runtime's workers and make GETs queue behind it.
    let permit = st
        .upload_permits
        .clone()
        .acquire_owned()
        .await
        .map_err(ApiError::internal)?;
    let bytes = temp.read_back().await?;
    let len = bytes.len() as i64;
    let sha = tokio::task::spawn_blocking(move || {
        crate::merl::Merl::from_bytes(&bytes).map(|m| m.sha256_hex())
    })
    .await
    .map_err(ApiError::internal)?
    .map_err(|reason| ApiError::unprocessable(reason.to_string()))?;
    // Renaming and fsyncing the object is I/O, not CPU: let the next upload be parsed meanwhile.
    drop(permit);
    // New bytes count to the uploader's quota; the same bytes again return the stored
    // material (first name, first owner) whatever the quota.
    if let (Some(owner), Some(quotas)) = (&caller.name, caller.quotas)
        && st.store.get_material(&sha).await?.is_none()
    {
        let used = st.store.usage(owner).await?.stored_bytes;
        if used.saturating_add(len) > quotas.stored_bytes {
            return Err(ApiError::too_many(
                format!(
                    "the quota of stored bytes is used up: '{owner}' stores {used} bytes of \
                     materials and may store {}; this upload of {len} bytes would pass it. \
                     Delete a material of yours (DELETE /v1/materials/{{id}}) first",
                    quotas.stored_bytes
                ),
                3600,
            ));
        }
    }
    st.store.put_object_temp(&sha, temp).await?;
    let (row, created) = st
        .store
        .insert_material(&sha, q.name.as_deref(), len, caller.name.as_deref())
        .await?;
    tracing::info!(sha = %sha, created, "material uploaded");
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let location = format!("/v1/materials/{sha}");
    Ok((
        status,
        [(header::LOCATION, location)],
        Json(Material::from(row)),
    )
        .into_response())
}

/// List materials, newest first.
#[utoipa::path(
    get,
    path = "/v1/materials",
    tag = "materials",
    params(PageQuery),
    responses(
        (status = 200, description = "OK", body = MaterialPage),
        (status = 400, description = "A query parameter the route does not take, with the ones it takes", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid request, with the reason", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_materials(
    State(st): State<AppState>,
    Query(q): Query<PageQuery>,
) -> Result<Json<MaterialPage>, ApiError> {
    let (limit, offset) = page(q.limit, q.offset)?;
    let (rows, total) = st.store.list_materials(limit, offset).await?;
    Ok(Json(MaterialPage {
        items: rows.into_iter().map(Material::from).collect(),
        total,
        limit,
        offset,
    }))
}

fn check_sha(id: &str) -> Result<(), ApiError> {
    if crate::store::is_sha256_hex(id) {
        Ok(())
    } else {
        Err(ApiError::not_found(format!(
            "no material '{id}': material ids are the sha256 of the bytes, 64 lowercase hex digits"
        )))
    }
}

/// One material.
#[utoipa::path(
    get,
    path = "/v1/materials/{id}",
    tag = "materials",
    operation_id = "get_material",
    params(("id" = String, Path, description = "The material's sha256")),
    responses(
        (status = 200, description = "OK", body = Material),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_material(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Material>, ApiError> {
    check_sha(&id)?;
    match st.store.get_material(&id).await? {
        Some(row) => Ok(Json(Material::from(row))),
        None => Err(ApiError::not_found(format!(
            "no material {id}; upload it with POST /v1/materials"
        ))),
    }
}

/// Delete a material, its jobs and its fits.
#[utoipa::path(
    delete,
    path = "/v1/materials/{id}",
    tag = "materials",
    params(("id" = String, Path, description = "The material's sha256")),
    responses(
        (status = 204, description = "Deleted"),
        (status = 403, description = "The material belongs to another token (only its owner or an admin may delete it)", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "A job on it is queued or running", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_material(
    State(st): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    check_sha(&id)?;
    let Some(row) = st.store.get_material(&id).await? else {
        return Err(ApiError::not_found(format!("no material {id}")));
    };
    caller.check_may_change(&format!("material {id}"), row.owner.as_deref(), "delete")?;
    if st.store.delete_material(&id).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::not_found(format!("no material {id}")))
    }
}
