"""report jobs: reports and large exports computed by one report process per host

Revision ID: 0008_report_jobs
Revises: 0007_custom_questionnaires
Create Date: 2027-02-15 10:00:00.000000
"""
from alembic import op
import sqlalchemy as sa


revision = '0008_report_jobs'
down_revision = '0007_custom_questionnaires'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('report_jobs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('study_id', sa.Integer(), nullable=False),
    sa.Column('kind', sa.String(length=20), nullable=False),
    sa.Column('params', sa.JSON(), nullable=False),
    sa.Column('status', sa.String(length=10), nullable=False),
    sa.Column('progress', sa.Float(), nullable=False),
    sa.Column('message', sa.String(length=200), nullable=False),
    sa.Column('error', sa.Text(), nullable=True),
    sa.Column('result', sa.LargeBinary(), nullable=True),
    sa.Column('claimed_by', sa.String(length=200), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('heartbeat_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['study_id'], ['studies.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sqlite_autoincrement=True
    )
    op.create_index(op.f('ix_report_jobs_status'), 'report_jobs', ['status'], unique=False)
    op.create_index(op.f('ix_report_jobs_study_id'), 'report_jobs', ['study_id'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_report_jobs_study_id'), table_name='report_jobs')
    op.drop_index(op.f('ix_report_jobs_status'), table_name='report_jobs')
    op.drop_table('report_jobs')
