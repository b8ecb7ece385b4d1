"""``/v1/parts``: mesh uploads (STL/OBJ/PLY), validated, stored by sha256."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path as FsPath
from typing import Annotated, Any, Literal

from fastapi import (
    APIRouter,
    Depends,
    File,
    Form,
    Header,
    Path,
    Query,
    Request,
    Response,
    UploadFile,
)

from api_schemas.resources import PartModel, PartPage
from planning.errors import PartError
from planning.parts import load_part
from service.auth import require
from service.problems import ApiError
from service.routers.common import (
    IdempotencyKey,
    etag_matches,
    not_found,
    problems,
    resource_page,
    state,
)

__all__ = ["router"]

router = APIRouter(prefix="/v1/parts", tags=["parts"])
PartId = Annotated[str, Path(pattern=r"^[0-9a-f]{64}$", description="sha256 of the file.")]
_HDR = {"schema": {"type": "string"}}


def _part_response(body: dict[str, Any], status: int) -> Response:
    return Response(
        PartModel(**body).model_dump_json(),
        status_code=status,
        media_type="application/json",
        headers={"ETag": f'"{body["id"]}"', "Location": f"/v1/parts/{body['id']}"},
    )


def _bad_file(msg: str) -> ApiError:
    return ApiError(
        422,
        msg,
        slug="invalid-part",
        title="Part mesh rejected",
        errors=[{"loc": ["body", "file"], "msg": msg, "type": "invalid_part"}],
    )


@router.post(
    "",
    operation_id="uploadPart",
    status_code=201,
    response_model=PartModel,
    summary="Upload a part mesh (validated; same bytes give the same id)",
    responses={
        200: {"model": PartModel, "description": "Already stored with these units."},
        201: {"description": "Stored.", "headers": {"Location": _HDR, "ETag": _HDR}},
        **problems(409, 413),
    },
)
def upload_part(
    request: Request,
    file: Annotated[UploadFile, File(description="STL (ASCII or binary), OBJ or PLY.")],
    units: Annotated[Literal["m", "mm"], Form(description="Units of the file's coordinates.")],
    name: Annotated[str | None, Form(min_length=1, max_length=200)] = None,
    file_type: Annotated[Literal["stl", "obj", "ply"] | None, Form()] = None,
    _key: str | None = Depends(IdempotencyKey),
    _p: Any = Depends(require("write")),
) -> Response:
    st = state(request)
    data = file.file.read()
    filename = file.filename or "part"
    ext = FsPath(filename).suffix.lower().lstrip(".")
    ftype = file_type or (ext if ext in ("stl", "obj", "ply") else None)
    if ftype is None:
        raise _bad_file(
            f"cannot tell the mesh format of {filename!r}: give file_type (stl, obj or ply) "
            "or a file name ending in .stl, .obj or .ply"
        )
    digest = hashlib.sha256(data).hexdigest()
    existing = st.store.get_resource("part", digest)
    if existing is not None:
        if existing.body["units"] != units:
            raise ApiError(
                409,
                f"these bytes are stored as part {digest} with units={existing.body['units']!r}; "
                f"the same file cannot also be {units!r}",
                slug="part-units-conflict",
            )
        return _part_response(existing.body, 200)
    part_name = name or (FsPath(filename).stem or "part")
    try:
        part = load_part(data, units, file_type=ftype, name=part_name)
    except PartError as exc:
        raise _bad_file(str(exc)) from exc
    lo, hi = part.bounds
    body = {
        "id": digest,
        "name": part_name,
        "file_type": ftype,
        "units": units,
        "size_bytes": len(data),
        "n_vertices": len(part.mesh.vertices),
        "n_faces": part.n_faces,
        "area_m2": float(part.area),
        "bounds_m": [list(map(float, lo)), list(map(float, hi))],
        "warnings": list(part.warnings),
        "created_at": time.time(),
    }
    st.blobs.put("part", data, ftype)
    rec, created = st.store.put_resource("part", digest, body)
    return _part_response(rec.body, 201 if created else 200)


@router.get(
    "",
    operation_id="listParts",
    response_model=PartPage,
    summary="List uploaded parts, newest first",
    responses=problems(400),
)
def list_parts(
    request: Request,
    page_size: Annotated[int, Query(ge=1, le=1000)] = 50,
    page_token: Annotated[str | None, Query(max_length=512)] = None,
    _p: Any = Depends(require("read")),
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
    _p: Any = Depends(require("read")),
) -> Response:
    rec = state(request).store.get_resource("part", part_id)
    if rec is None:
        raise not_found("part", part_id)
    if etag_matches(if_none_match, f'"{part_id}"'):
        return Response(status_code=304, headers={"ETag": f'"{part_id}"'})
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
    _p: Any = Depends(require("read")),
) -> Response:
    from fastapi.responses import FileResponse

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
