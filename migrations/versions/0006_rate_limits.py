"""rate limits counted in the database, shared by every server process and host

Revision ID: 0006_rate_limits
Revises: 0005_console_sessions
Create Date: 2027-02-01 10:00:00.000000
"""
from alembic import op
import sqlalchemy as sa


revision = '0006_rate_limits'
down_revision = '0005_console_sessions'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('rate_limits',
    sa.Column('name', sa.String(length=40), nullable=False),
    sa.Column('key', sa.String(length=200), nullable=False),
    sa.Column('window_start', sa.BigInteger(), nullable=False),
    sa.Column('hits', sa.Integer(), nullable=False),
    sa.PrimaryKeyConstraint('name', 'key', 'window_start')
    )


def downgrade() -> None:
    op.drop_table('rate_limits')
