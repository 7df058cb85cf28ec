"""Alembic environment of the inspection database. It runs on the connection that
:func:`bridgetwin.defects.database.migrate` hands it (``config.attributes["connection"]``),
or on ``sqlalchemy.url`` when alembic is run by hand."""

from alembic import context
from sqlalchemy import engine_from_config, pool

from bridgetwin.defects.schema import Base

config = context.config
target_metadata = Base.metadata


def run() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        context.configure(connection=connection, target_metadata=target_metadata, render_as_batch=True)
        with context.begin_transaction():
            context.run_migrations()
        return
    engine = engine_from_config(config.get_section(config.config_ini_section, {}), prefix="sqlalchemy.", poolclass=pool.NullPool)
    with engine.connect() as connection:
        context.configure(connection=connection, target_metadata=target_metadata, render_as_batch=True)
        with context.begin_transaction():
            context.run_migrations()


run()
