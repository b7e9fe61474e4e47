"""Where bytes live (DESIGN §20): a location (a directory or an fsspec URL such as s3://…),
the result store and the asset store on it."""
