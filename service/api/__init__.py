"""The HTTP layer, the only package that imports FastAPI or Starlette: dependencies, auth,
middleware, the audit, problem responses, the OpenAPI document, the routers and the
playground."""
