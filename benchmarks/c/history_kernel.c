/* The lag sums and the mode fold of fodesign/fde/c/loop.c (same loops, blocks of 2048
 * entries), compiled twice by benchmarks/history_fma.py: NAME/FOLD name each build. */
typedef long long I;
#define JB 2048
void NAME(const double *Z, I dim, I KZ, const double *W0, const double *W1, double s0,
  double *restrict yp, double *restrict base){
  I kk,j,j0; const double *f0 = Z+(KZ-1)*dim;
  for(j0=0;j0<dim;j0+=JB){ I j1=j0+JB<dim?j0+JB:dim;
    for(j=j0;j<j1;++j) yp[j]=base[j]=0.0;
    for(kk=0;kk+4<=KZ-1;kk+=4){
      const double *restrict z0=Z+kk*dim,*restrict z1=z0+dim,*restrict z2=z1+dim,*restrict z3=z2+dim;
      const double a0=W0[kk],a1=W0[kk+1],a2=W0[kk+2],a3=W0[kk+3];
      const double b0=W1[kk],b1=W1[kk+1],b2=W1[kk+2],b3=W1[kk+3];
      for(j=j0;j<j1;++j){ yp[j]+=a0*z0[j]+a1*z1[j]+a2*z2[j]+a3*z3[j]; base[j]+=b0*z0[j]+b1*z1[j]+b2*z2[j]+b3*z3[j]; }
    }
    for(;kk<KZ-1;++kk){ const double w0=W0[kk],w1=W1[kk],*restrict zk=Z+kk*dim; for(j=j0;j<j1;++j){yp[j]+=w0*zk[j]; base[j]+=w1*zk[j];} }
    for(j=j0;j<j1;++j) base[j]+=s0*f0[j];
  }
}
void FOLD(double *Z, I dim, I K, const double *old, const double *E, const double *qB){
  for(I j0=0;j0<dim;j0+=JB){ I j1=j0+JB<dim?j0+JB:dim;
    for(I l=0;l<K;++l){ double *restrict H=Z+l*dim; const double *El=E+l*8; double q=qB[l];
      for(I j=j0;j<j1;++j){ double a=El[0]*old[j]; for(int i=1;i<8;++i) a+=El[i]*old[i*dim+j]; H[j]=H[j]*q+a; } } }
}
