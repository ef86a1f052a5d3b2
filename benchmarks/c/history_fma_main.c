/* Times the two builds of history_kernel.c side by side (benchmarks/history_fma.py):
 * argv: states, steps; K = 74 modes, B = 8 (a fold every 8 steps). */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef long long I;
void lags_off(const double*,I,I,const double*,const double*,double,double*,double*);
void lags_fma(const double*,I,I,const double*,const double*,double,double*,double*);
void fold_off(double*,I,I,const double*,const double*,const double*);
void fold_fma(double*,I,I,const double*,const double*,const double*);
static double now(void){ struct timespec t; clock_gettime(CLOCK_MONOTONIC,&t); return t.tv_sec+1e-9*t.tv_nsec; }
int main(int argc, char**argv){
  I dim=atoi(argv[1]), K=74, KZ=K+18, n=atoi(argv[2]);
  double *Z=malloc(8*KZ*dim), *yp=malloc(8*dim), *base=malloc(8*dim), W0[128], W1[128], E[74*8], qB[74];
  for(I i=0;i<KZ*dim;++i) Z[i]=(double)((i*2654435761ULL)%1000)/1000.0;
  for(I k=0;k<KZ;++k){W0[k]=1.0/(k+1);W1[k]=1.0/(k+2);} for(I i=0;i<K*8;++i)E[i]=0.1; for(I i=0;i<K;++i)qB[i]=0.5;
  for(int rep=0;rep<4;++rep){
    double t0=now(); for(I s=0;s<n;++s){ lags_off(Z,dim,KZ,W0,W1,0.3,yp,base); if(s%8==7) fold_off(Z,dim,K,Z+K*dim,E,qB);} double a=(now()-t0)/n;
    t0=now(); for(I s=0;s<n;++s){ lags_fma(Z,dim,KZ,W0,W1,0.3,yp,base); if(s%8==7) fold_fma(Z,dim,K,Z+K*dim,E,qB);} double b=(now()-t0)/n;
    printf("dim %lld: per step no-FMA %.3f ms, FMA %.3f ms (%.2fx); per entry %.1f / %.1f ns\n", dim, a*1e3, b*1e3, a/b, a/dim*1e9, b/dim*1e9);
  }
  return 0;
}
