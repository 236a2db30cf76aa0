"""custom questionnaires and outcomes: an answer may be a text (choice, multi, text items) and
mark a failed attention check; a participant keeps the join link's recruitment parameters

Revision ID: 0007_custom_questionnaires
Revises: 0006_rate_limits
Create Date: 2027-02-01 10:00:00.000000
"""
from alembic import op
import sqlalchemy as sa


revision = '0007_custom_questionnaires'
down_revision = '0006_rate_limits'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('questionnaire_answers', schema=None) as batch_op:
        batch_op.alter_column('value', existing_type=sa.Float(), nullable=True)
        batch_op.add_column(sa.Column('text', sa.Text(), nullable=True))
        batch_op.add_column(sa.Column('attention_failed', sa.Boolean(), nullable=True))
    with op.batch_alter_table('participants', schema=None) as batch_op:
        batch_op.add_column(sa.Column('recruitment_parameters', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('participants', schema=None) as batch_op:
        batch_op.drop_column('recruitment_parameters')
    op.execute("DELETE FROM questionnaire_answers WHERE value IS NULL")
    with op.batch_alter_table('questionnaire_answers', schema=None) as batch_op:
        batch_op.drop_column('attention_failed')
        batch_op.drop_column('text')
        batch_op.alter_column('value', existing_type=sa.Float(), nullable=False)
