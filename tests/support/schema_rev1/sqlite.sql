-- The job store schema as shimmy created it before migrations existed (metadata.create_all
-- of app/service/store.py at commit eff8f2e, sqlite dialect): schema revision 0001, no
-- alembic_version table. Used by tests/system/test_store_lifecycle.py.

CREATE TABLE shimmy_jobs (
	id VARCHAR(32) NOT NULL,
	kind VARCHAR(64) NOT NULL,
	state VARCHAR(16) NOT NULL,
	progress FLOAT NOT NULL,
	request TEXT NOT NULL,
	created_at DATETIME NOT NULL,
	started_at DATETIME,
	finished_at DATETIME,
	updated_at DATETIME NOT NULL,
	cancel_requested BOOLEAN NOT NULL,
	error_reason TEXT,
	error_type VARCHAR(128),
	resubmitted_from VARCHAR(32),
	resubmitted_as VARCHAR(32),
	event_seq INTEGER NOT NULL,
	PRIMARY KEY (id)
);

CREATE INDEX ix_shimmy_jobs_created_at ON shimmy_jobs (created_at);

CREATE INDEX ix_shimmy_jobs_state ON shimmy_jobs (state);

CREATE TABLE shimmy_job_events (
	job_id VARCHAR(32) NOT NULL,
	seq INTEGER NOT NULL,
	type VARCHAR(16) NOT NULL,
	state VARCHAR(16) NOT NULL,
	progress FLOAT NOT NULL,
	message TEXT,
	at DATETIME NOT NULL,
	PRIMARY KEY (job_id, seq),
	FOREIGN KEY(job_id) REFERENCES shimmy_jobs (id)
);

CREATE TABLE shimmy_job_results (
	job_id VARCHAR(32) NOT NULL,
	result TEXT NOT NULL,
	created_at DATETIME NOT NULL,
	PRIMARY KEY (job_id),
	FOREIGN KEY(job_id) REFERENCES shimmy_jobs (id)
);
