"""``/v1/parts``: part uploads (STL/OBJ/PLY/GLB meshes, STEP/IGES CAD), validated, stored by sha256."""

from __future__ import annotations

import hashlib
import time
import uuid
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Annotated, Any, Literal

from fastapi import (
    APIRouter,
    File,
    Form,
    Header,
    Path,
    Request,
    Response,
    UploadFile,
)
from fastapi.responses import FileResponse

from api_schemas.parts import FileType
from api_schemas.resources import PartModel, PartPage
from planning.errors import PartError
from planning.parts import FILE_TYPES, load_part, precheck_part_bytes
from service.partcheck import geometry_fields, part_limits
from service.problems import ApiError
from service.web.deps import IdempotencyKeyHeader, ReadScope, WriteScope
from service.web.routers.common import (
    PageSize,
    PageToken,
    etag_matches,
    not_found,
    problems,
    resource_page,
    state,
)

if TYPE_CHECKING:
    from service.web.deps import AppState

__all__ = ["router"]

router = APIRouter(prefix="/v1/parts", tags=["parts"])
PartId = Annotated[str, Path(pattern=r"^[0-9a-f]{64}$", description="sha256 of the file.")]
_HDR = {"schema": {"type": "string"}}


def _etag(body: dict[str, Any]) -> str:
    # The metadata changes once, when a background check ends: the state is in the tag.
    st = body.get("state", "ready")
    return f'"{body["id"]}"' if st == "ready" else f'"{body["id"]}.{st}"'


def _part_response(body: dict[str, Any], status: int) -> Response:
    """The part as stored; ``Retry-After`` while its check runs."""
    return Response(
        PartModel(**body).model_dump_json(),
        status_code=status,
        media_type="application/json",
        headers={
            "ETag": _etag(body),
            "Location": f"/v1/parts/{body['id']}",
            **({"Retry-After": "1"} if body.get("state") == "checking" else {}),
        },
    )


def _bad_file(msg: str) -> ApiError:
    return ApiError(
        422,
        msg,
        slug="invalid-part",
        title="Part mesh rejected",
        errors=[{"loc": ["body", "file"], "msg": msg, "type": "invalid_part"}],
    )


_UNITS = Literal["m", "cm", "mm", "in"]
_FILE_TYPES = FILE_TYPES


@router.post(
    "",
    operation_id="uploadPart",
    status_code=201,
    response_model=PartModel,
    summary="Upload a part mesh (same bytes give the same id)",
    description="Files up to THERMOPLAN_PART_INLINE_MAX_BYTES (default 4 MiB, ~80k binary "
    "STL faces) are validated in the request: 201 with the geometry, or 422 with the reason. "
    "Larger files (up to THERMOPLAN_MAX_UPLOAD_BYTES, default 64 MiB, and at most "
    "THERMOPLAN_MAX_PART_FACES = 2,000,000 faces) are stored and answered with 202: the part "
    "is `checking` while a `part_validate` job validates it; poll the Location.",
    responses={
        200: {"model": PartModel, "description": "Already stored with these units."},
        201: {"description": "Stored and validated.", "headers": {"Location": _HDR, "ETag": _HDR}},
        202: {
            "model": PartModel,
            "description": "Stored; validation runs in the background (state `checking`).",
            "headers": {"Location": _HDR, "ETag": _HDR},
        },
        **problems(409, 413),
    },
)
def upload_part(
    request: Request,
    file: Annotated[
        UploadFile,
        File(description="STL (ASCII or binary), OBJ, PLY, GLB, or CAD as STEP or IGES."),
    ],
    units: Annotated[
        _UNITS,
        Form(
            description="Units of the file's coordinates: m, cm, mm or in (inch, 25.4 mm); "
            "a STEP/IGES file's declared unit wins."
        ),
    ],
    name: Annotated[str | None, Form(min_length=1, max_length=200)] = None,
    file_type: Annotated[
        FileType | None,
        Form(description="File format; taken from the file name's extension when absent."),
    ] = None,
    *,
    _key: IdempotencyKeyHeader,
    _p: WriteScope,
) -> Response:
    st = state(request)
    data = file.file.read()
    filename = file.filename or "part"
    ftype = _file_type(filename, file_type)
    digest = hashlib.sha256(data).hexdigest()
    existing = st.store.get_resource("part", digest)
    if existing is not None:
        _same_units(existing.body, digest, units)
        return _part_response(existing.body, 200)
    part_name = name or (FsPath(filename).stem or "part")
    body: dict[str, Any] = {
        "id": digest,
        "name": part_name,
        "file_type": ftype,
        "units": units,
        "size_bytes": len(data),
        "created_at": time.time(),
    }
    if len(data) > st.settings.part_inline_max_bytes:
        return _store_for_background_check(st, data, body)
    try:
        part = load_part(
            data, units, file_type=ftype, name=part_name, limits=part_limits(st.settings)
        )
    except PartError as exc:
        raise _bad_file(str(exc)) from exc
    body.update(geometry_fields(part))
    st.blobs.put("part", data, ftype)
    rec, created = st.store.put_resource("part", digest, body)
    return _part_response(rec.body, 201 if created else 200)


def _file_type(filename: str, file_type: str | None) -> str:
    """The stated format, else the file name's extension; 422 when neither tells."""
    ext = FsPath(filename).suffix.lower().lstrip(".")
    ftype = file_type or (ext if ext in _FILE_TYPES else None)
    if ftype is None:
        raise _bad_file(
            f"cannot tell the format of {filename!r}: give file_type ({', '.join(_FILE_TYPES)}) "
            f"or a file name ending in one of them"
        )
    return ftype


def _same_units(stored: dict[str, Any], digest: str, units: str) -> None:
    """409 when the same bytes are already stored under other units."""
    if stored["units"] != units:
        raise ApiError(
            409,
            f"these bytes are stored as part {digest} with units={stored['units']!r}; "
            f"the same file cannot also be {units!r}",
            slug="part-units-conflict",
        )


def _store_for_background_check(st: AppState, data: bytes, body: dict[str, Any]) -> Response:
    """Store the bytes, create the part as ``checking`` and queue its ``part_validate`` job."""
    try:  # the cheap structural checks still answer at once (truncated STL, empty, ...)
        precheck_part_bytes(data, body["file_type"], st.settings.max_part_faces)
    except PartError as exc:
        raise _bad_file(str(exc)) from exc
    digest = body["id"]
    st.blobs.put("part", data, body["file_type"])
    job_id = uuid.uuid4().hex
    body.update(state="checking", check_job_id=job_id)
    rec, created = st.store.put_resource("part", digest, body)
    if created:
        st.store.create_job(
            job_id, "part_validate", {"kind": "part_validate", "part_id": digest}, None
        )
    return _part_response(rec.body, 202 if created else 200)


@router.get(
    "",
    operation_id="listParts",
    response_model=PartPage,
    summary="List uploaded parts, newest first",
    responses=problems(400),
)
def list_parts(
    request: Request,
    page_size: PageSize = 50,
    page_token: PageToken = None,
    *,
    _p: ReadScope,
) -> PartPage:
    bodies, token = resource_page(request, "part", page_size, page_token)
    return PartPage(parts=[PartModel(**b) for b in bodies], next_page_token=token)


@router.get(
    "/{part_id}",
    operation_id="getPart",
    response_model=PartModel,
    summary="Get a part's metadata",
    responses={
        200: {"headers": {"ETag": _HDR}},
        304: {"description": "Not modified (If-None-Match matches the ETag)."},
        **problems(404),
    },
)
def get_part(
    request: Request,
    part_id: PartId,
    if_none_match: Annotated[str | None, Header(max_length=1024)] = None,
    *,
    _p: ReadScope,
) -> Response:
    rec = state(request).store.get_resource("part", part_id)
    if rec is None:
        raise not_found("part", part_id)
    if etag_matches(if_none_match, _etag(rec.body)):
        return Response(status_code=304, headers={"ETag": _etag(rec.body)})
    return _part_response(rec.body, 200)


@router.get(
    "/{part_id}/file",
    operation_id="downloadPart",
    summary="Download the part's mesh file as uploaded",
    response_class=Response,
    responses={
        200: {
            "description": "The uploaded bytes (sha256 = part id).",
            "content": {
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}}
            },
        },
        304: {"description": "Not modified (If-None-Match matches the ETag)."},
        **problems(404),
    },
)
def download_part(
    request: Request,
    part_id: PartId,
    if_none_match: Annotated[str | None, Header(max_length=1024)] = None,
    *,
    _p: ReadScope,
) -> Response:
    st = state(request)
    rec = st.store.get_resource("part", part_id)
    if rec is None:
        raise not_found("part", part_id)
    etag = f'"{part_id}"'
    if etag_matches(if_none_match, etag):
        return Response(status_code=304, headers={"ETag": etag})
    return FileResponse(
        st.blobs.path("part", part_id, rec.body["file_type"]),
        media_type="application/octet-stream",
        filename=f"{rec.body['name']}.{rec.body['file_type']}",
        headers={"ETag": etag},
    )
